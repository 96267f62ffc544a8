"""PNG plots of the static design analysis (paper Figs. 8, 9, 10, 12)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..output.atomic import write_png  # noqa: E402


def _figure(panels: int = 1):
    """One 7 x 4.5 in panel, or `panels` side by side in an 11 in wide figure."""
    if panels == 1:
        return plt.subplots(figsize=(7, 4.5), layout="constrained")
    return plt.subplots(1, panels, figsize=(11, 4.5), layout="constrained")


def _write(fig, axes, place: Callable[[str], Path], name: str, names: list[str]) -> None:
    """Every panel gets the same grid and legend; the figure goes to place(name), recorded in `names`."""
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    write_png(fig, place(name))
    names.append(name)


def write_plots(c: dict, place: Callable[[str], Path] | Path) -> list[str]:
    """Figs. 8, 9, 10 and 12 from characteristic_curves()' dict, each at place(name) (or into a folder);
    returns the file names."""
    if isinstance(place, Path):
        folder = place
        place = lambda name: folder / name  # noqa: E731
    names: list[str] = []
    th, l = c["theta_deg"], c["l"]

    fig, ax = _figure()
    f8 = c["fig8"]
    ax.plot(f8["theta_deg_kinematics"], 1e3 * f8["l_kinematics"], ls="--", c="0.45", lw=1.0,
            label="l(theta_R), crank slider kinematics (Eqs. 23-27), 0-190 deg as the paper")
    ax.plot(f8["theta_deg"], 1e3 * f8["l"], lw=2.0, label="l(theta_R) read from the plant FMU (where l rises)")
    ax.axvspan(120, 190, alpha=0.12, color="tab:green", label="usable crank range [120, 190] deg (end stops)")
    ax.axhline(9.6, ls=":", c="k", lw=0.8)
    ax.axhline(30.2, ls=":", c="k", lw=0.8, label="paper's l range 9.6 / 30.2 mm")
    ax.set_xlim(0, 190)
    ax.set(xlabel="crank angle theta_R [deg]", ylabel="effective length l [mm]",
           title="Fig. 8 (paper): effective length vs stiffness motor angle")
    _write(fig, [ax], place, "fig08_l_vs_theta_R.png", names)

    fig, ax = _figure()
    for i in np.linspace(0, len(th) - 1, 6).astype(int):
        ax.plot(c["fig9"]["torque"], np.degrees(c["fig9"]["psi"][i]), label=f"l = {1e3 * l[i]:.1f} mm")
    ax.axhline(8.0, c="r", ls="--", lw=0.8, label="baffle limit 8 deg")
    ax.axvline(25.0, c="k", ls=":", lw=0.8, label="reducer rated 25 N.m")
    ax.set(xlabel="external torque T [N.m]", ylabel="passive deflection psi [deg]",
           title="Fig. 9 (paper): deflection vs external torque and effective length")
    _write(fig, [ax], place, "fig09_psi_vs_torque.png", names)

    # Fig. 10: K(l, psi). K depends mostly on l (cos(psi) >= 0.99 within 8 deg), so two panels
    fig, (ax, ax2) = _figure(2)
    psi, k = c["fig10"]["psi_deg"], c["fig10"]["K"]
    j0 = int(np.argmin(np.abs(psi)))
    ax.plot(1e3 * l, k[:, j0], label="psi = 0 deg")
    ax.plot(1e3 * l, k[:, -1], ls="--", label=f"psi = {psi[-1]:g} deg")
    ax.axhline(368, c="k", ls=":", lw=0.8)
    ax.axhline(3968, c="k", ls=":", lw=0.8, label="paper's range 368 / 3968 N.m/rad")
    ax.set(xlabel="effective length l [mm]", ylabel="joint stiffness K [N.m/rad]", title="K vs l")
    for i in np.linspace(0, len(th) - 1, 5).astype(int):
        ax2.plot(psi, k[i] / k[i, j0], marker=".", lw=1.0,
                 label=f"l = {1e3 * l[i]:.1f} mm (K0 = {k[i, j0]:.0f} N.m/rad)")
    ax2.set(xlabel="passive deflection psi [deg]", ylabel="K / K(psi = 0) [1]",
            title="relative change with psi (the same for every l)")
    fig.suptitle("Fig. 10 (paper): stiffness vs effective length and deflection "
                 "(Eq. 22, corrected denominator l^3 + 3 L l^2)")
    _write(fig, [ax, ax2], place, "fig10_K_vs_l_psi.png", names)

    fig, ax = _figure()
    ax.plot(1e3 * l, c["fig12"]["tau_f"], label=f"T_f at T = {c['fig12']['T']:g} N.m, f = 0.1 (plant FMU)")
    ax.set(xlabel="effective length l [mm]", ylabel="resistance moment T_f [N.m]",
           title="Fig. 12 (paper): resistance moment vs effective length")
    _write(fig, [ax], place, "fig12_Tf_vs_l.png", names)
    return names
