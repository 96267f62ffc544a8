"""vsj-cosim design: the static design analysis (crank synthesis Eqs. 1-4, Figs. 8-12), paper values beside ours."""
from __future__ import annotations

import argparse
import json
from pathlib import Path



PAPER_SYNTHESIS = {"R_c": 43.86, "cos_beta": 0.9169, "L1": 13.96, "L2": 34.47, "L3": 11.32, "gamma_min_deg": 42.81}
# theta_R (deg) -> l (mm), K (N.m/rad): check values of the corrected Eqs. 22, 27 (docs/model.md)
REFERENCE_POINTS = {120: (9.680, 3901.1), 130: (12.535, 2286.2), 150: (19.041, 953.3), 170: (25.410, 516.2),
                    190: (30.272, 354.1)}


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("design", help="static design analysis: crank synthesis (Eqs. 1-4), Figs. 8-12",
                       description="Crank slider synthesis (Eqs. 1-4) and the characteristic curves of Figs. 8-12 "
                                   "(l vs theta_R, psi vs torque and l, K vs l and psi, T_f vs l), read from the "
                                   "plant FMU, as PNG plots and a table with the paper's values beside ours.")
    p.add_argument("--out", type=Path, metavar="DIR", default=Path("results") / "design",
                   help="output folder (default results/design/)")
    p.add_argument("--theta", type=float, default=20.0, metavar="DEG", help="crank polar angle theta (default 20)")
    p.add_argument("--stroke", type=float, default=30.0, metavar="MM", help="slider stroke H (default 30 mm)")
    p.add_argument("--no-plot", action="store_true", help="do not write PNG plots")
    p.set_defaults(func=run)


def _row(name: str, ours: str, paper: str, note: str = "") -> tuple[str, str, str, str]:
    return (name, ours, paper, note)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    import numpy as np  # noqa: PLC0415
    from ...fmi import fmus  # noqa: PLC0415
    from ...output.resultset import ResultSet, check_output_folder  # noqa: PLC0415
    from ...vsj.design import ERRATUM, FIG9_NOTE, K_RANGE_NOTE, characteristic_curves, crank_synthesis, transmission_angle  # noqa: PLC0415
    check_output_folder(args.out)  # before the work: a bad --out exits 2 at once
    fmus.ensure_built(["VSJPlant"])
    syn = crank_synthesis(args.theta, args.stroke)
    gamma_chosen = transmission_angle(14.0, 34.0, 12.0)
    curves = characteristic_curves(fmus.own_fmu_path("VSJPlant"))
    rng = curves["range"]
    rows = [("-- crank slider synthesis (Eqs. 1-3), theta = %g deg, H = %g mm" % (args.theta, args.stroke), "", "", "")]
    units = {"R_c": "mm", "cos_beta": "", "L1": "mm", "L2": "mm", "L3": "mm", "gamma_min_deg": "deg"}
    for key, paper in PAPER_SYNTHESIS.items():
        rows.append(_row(f"  {key}", f"{getattr(syn, key):.4f} {units[key]}".strip(), f"{paper} {units[key]}".strip(),
                         "Eq. 2 writes R for R_c" if key == "L3" else ""))
    rows.append(_row("  gamma_min with L1, L2, L3 = 14, 34, 12 mm (Eq. 4)", f"{gamma_chosen:.2f} deg", "40.12 deg"))
    rows.append(("-- effective length and stiffness (Figs. 8, 10; Eqs. 22, 27), from the plant FMU", "", "", ""))
    th = curves["theta_deg"]
    for t, (l_ref, k_ref) in REFERENCE_POINTS.items():
        i = int(np.argmin(np.abs(th - t)))
        rows.append(_row(f"  theta_R = {t} deg: l, K", f"{1e3 * curves['l'][i]:.3f} mm, {curves['K0'][i]:.1f} N.m/rad",
                         f"{l_ref} mm, {k_ref} N.m/rad", "reference: corrected Eq. 22 (docs/model.md)"))
    rows.append(_row("  l range over theta_R in [120, 190] deg", f"[{1e3 * rng['l_min']:.3f}, {1e3 * rng['l_max']:.3f}] mm",
                     "[9.6, 30.2] mm", "paper rounds"))
    rows.append(_row("  K range (psi = 0)", f"[{rng['K_min']:.1f}, {rng['K_max']:.1f}] N.m/rad", "[368, 3968] N.m/rad",
                     "DEVIATION: see note"))
    rows.append(_row("  K at the paper's l = 9.6 mm", f"{rng['K_at_l_9.6mm']:.1f} N.m/rad", "3968 N.m/rad",
                     f"theta_R = {rng['theta_at_l_9.6mm']:.2f} deg, below the 120 deg stop"))
    rows.append(_row("  theta_R where K = 368 N.m/rad", f"{rng['theta_at_K_368']:.1f} deg", "(190 deg implied)"))
    rows.append(("-- deflection (Fig. 9, Eq. 20)", "", "", ""))
    rows.append(_row("  max psi at the rated 25 N.m", f"{rng['psi_max_at_25Nm_deg']:.2f} deg", "up to 8 deg",
                     "DEVIATION: see note"))
    rows.append(("-- clamp resistance moment (Fig. 12, Eqs. 28-29), T = 20 N.m, f = 0.1", "", "", ""))
    f12 = curves["fig12"]
    for i, ref in ((0, 0.588), (-1, 1.387)):
        rows.append(_row(f"  T_f at l = {1e3 * curves['l'][i]:.2f} mm", f"{f12['tau_f'][i]:.3f} N.m",
                         f"{ref} N.m", "reference: Eqs. 28-29 at 9.6 / 30.2 mm (docs/model.md)"))
    notes = [ERRATUM, K_RANGE_NOTE, FIG9_NOTE,
             "Fig. 8 spans 0-190 deg as the paper's: the crank slider kinematics (Eqs. 23-27) over the whole range, "
             f"the plant FMU's l where it accepts a crank range (l rising, from {curves['fig8']['theta_deg'][0]:.0f} "
             "deg); the usable range [120, 190] deg between the end stops is marked."]
    text = _table(rows) + "\n" + "\n".join(f"NOTE: {n}" for n in notes) + "\n"
    print(text, end="")
    rs = ResultSet(args.out)
    try:
        names = _write(rs, args, text, syn, gamma_chosen, rng, notes, th, curves, f12)
        rs.commit()
    finally:
        rs.discard()
    print(f"wrote {rs.shown}/ (complete): {', '.join(names)}")
    return 0


def _write(rs, args, text, syn, gamma_chosen, rng, notes, th, curves, f12) -> list[str]:
    from ...output.atomic import write_text  # noqa: PLC0415
    from ...output.results import _clean  # noqa: PLC0415
    write_text(rs.path("design_table.txt"), text)
    data = {"synthesis": vars(syn), "gamma_min_chosen_deg": gamma_chosen, "paper_synthesis": PAPER_SYNTHESIS,
            "range": rng, "notes": notes,
            "curves": {"theta_deg": th.tolist(), "l_m": curves["l"].tolist(), "K0": curves["K0"].tolist(),
                       "fig12_tau_f": f12["tau_f"].tolist(), "fig12_tau_J": f12["tau_J"].tolist()}}
    write_text(rs.path("design.json"), json.dumps(_clean(data), indent=2) + "\n")
    names = ["design_table.txt", "design.json"]
    if not args.no_plot:
        from ...vsj.design_plots import write_plots  # noqa: PLC0415
        names += write_plots(curves, rs.path)
    return names


def _table(rows) -> str:
    w = [max(len(r[i]) for r in rows if r[1] or r[2]) for i in range(3)]
    w[2] = max(w[2], len('paper (or reference)'))
    lines = [f"{'quantity':<{w[0]}}  {'ours':<{w[1]}}  {'paper (or reference)':<{w[2]}}  note", "-" * (sum(w) + 12)]
    for r in rows:
        if not r[1] and not r[2]:
            lines.append(r[0])
        else:
            lines.append(f"{r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[2]:<{w[2]}}  {r[3]}".rstrip())
    return "\n".join(lines)
