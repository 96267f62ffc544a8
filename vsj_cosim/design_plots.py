"""PNG plots of the static design analysis (paper Figs. 8, 9, 10, 12)."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .atomic import write_bytes  # noqa: E402


def _save(fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes(path, buf.getvalue())


def write_plots(c: dict, out: Path) -> list[str]:
    names = []
    # Fig. 8
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    ax.plot(c["fig8"]["theta_deg"], 1e3 * c["fig8"]["l"], label="l(theta_R), plant FMU")
    ax.axvspan(120, 190, alpha=0.12, label="crank range [120, 190] deg")
    ax.axhline(9.6, ls=":", c="k", lw=0.8)
    ax.axhline(30.2, ls=":", c="k", lw=0.8, label="paper's l range 9.6 / 30.2 mm")
    ax.set(xlabel="crank angle theta_R [deg]", ylabel="effective length l [mm]",
           title="Fig. 8 (paper): effective length vs stiffness motor angle")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, out / "fig08_l_vs_theta_R.png")
    names.append("fig08_l_vs_theta_R.png")
    # Fig. 9
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    th, l = c["theta_deg"], c["l"]
    for i in np.linspace(0, len(th) - 1, 6).astype(int):
        ax.plot(c["fig9"]["torque"], np.degrees(c["fig9"]["psi"][i]), label=f"l = {1e3 * l[i]:.1f} mm")
    ax.axhline(8.0, c="r", ls="--", lw=0.8, label="baffle limit 8 deg")
    ax.axvline(25.0, c="k", ls=":", lw=0.8, label="reducer rated 25 N.m")
    ax.set(xlabel="external torque T [N.m]", ylabel="passive deflection psi [deg]",
           title="Fig. 9 (paper): deflection vs external torque and effective length")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, out / "fig09_psi_vs_torque.png")
    names.append("fig09_psi_vs_torque.png")
    # Fig. 10: K(l, psi). K depends mostly on l (cos(psi) >= 0.99 within 8 deg), so two panels
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    psi = c["fig10"]["psi_deg"]
    j0 = int(np.argmin(np.abs(psi)))
    ax.plot(1e3 * l, c["fig10"]["K"][:, j0], label="psi = 0 deg")
    ax.plot(1e3 * l, c["fig10"]["K"][:, -1], ls="--", label=f"psi = {psi[-1]:g} deg")
    ax.axhline(368, c="k", ls=":", lw=0.8)
    ax.axhline(3968, c="k", ls=":", lw=0.8, label="paper's range 368 / 3968 N.m/rad")
    ax.set(xlabel="effective length l [mm]", ylabel="joint stiffness K [N.m/rad]", title="K vs l")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    for i in np.linspace(0, len(th) - 1, 5).astype(int):
        ax2.plot(psi, c["fig10"]["K"][i] / c["fig10"]["K"][i, j0], marker=".", lw=1.0,
                 label=f"l = {1e3 * l[i]:.1f} mm (K0 = {c['fig10']['K'][i, j0]:.0f} N.m/rad)")
    ax2.set(xlabel="passive deflection psi [deg]", ylabel="K / K(psi = 0) [1]",
            title="relative change with psi (the same for every l)")
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(fontsize=8)
    fig.suptitle("Fig. 10 (paper): stiffness vs effective length and deflection "
                 "(Eq. 22, corrected denominator l^3 + 3 L l^2)")
    _save(fig, out / "fig10_K_vs_l_psi.png")
    names.append("fig10_K_vs_l_psi.png")
    # Fig. 12
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    ax.plot(1e3 * l, c["fig12"]["tau_f"], label=f"T_f at T = {c['fig12']['T']:g} N.m, f = 0.1 (plant FMU)")
    ax.set(xlabel="effective length l [mm]", ylabel="resistance moment T_f [N.m]",
           title="Fig. 12 (paper): resistance moment vs effective length")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, out / "fig12_Tf_vs_l.png")
    names.append("fig12_Tf_vs_l.png")
    return names
