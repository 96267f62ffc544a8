"""docs/robustness.md from the runs of bench/robustness.py (no figure in it is typed by hand)."""
from __future__ import annotations

import argparse
from typing import Callable

import numpy as np

import robustness_cases as rc

CI = Callable[[list[float]], tuple[float, float]]


def pct(x: float, digits: int = 2) -> str:
    return "n/a" if x != x else f"{100 * x:.{digits}f}"


def ms(x: float) -> str:
    return "n/a" if x != x else f"{1e3 * x:.0f}"


def case_table(res: dict, gs: str, seeds: list[int], ci95: CI) -> list[str]:
    rows = ["| case | sine mean % | sine max % | random mean % (95 % CI) | random max % (worst seed) "
            "| step overshoot % | rise ms | settling ms |", "|---|---|---|---|---|---|---|---|"]
    for i, case in enumerate(rc.cases()):
        sine = res[(gs, i, "sine")].metrics["tracking"]
        step = res[(gs, i, "step")].metrics["step"]
        rnd = [res[(gs, i, "random", s)].metrics["tracking"] for s in seeds]
        mean, half = ci95([r["mean"] for r in rnd])
        worst = max(r["max"] for r in rnd)
        rows.append(f"| {case.label} | {pct(sine['mean'])} | {pct(sine['max'])} | {pct(mean)} +- {pct(half)} "
                    f"| {pct(worst)} | {pct(step['overshoot'], 1)} | {ms(step['rise_time'])} "
                    f"| {ms(step['settling_time'])} |")
    return rows


def reference_table(res: dict, seeds: list[int]) -> list[str]:
    rows = ["| seed | realised mean N.m/rad | realised variance (N.m/rad)^2 |", "|---|---|---|"]
    means, variances = [], []
    for s in seeds:
        y = res[(rc.STUDIED_SETS[0], 0, "random", s)].columns["kref.y"]
        means.append(float(np.mean(y)))
        variances.append(float(np.var(y)))
        rows.append(f"| {s} | {means[-1]:.1f} | {variances[-1]:.0f} |")
    rows.append(f"| all {len(seeds)} | {np.mean(means):.1f} | {np.mean(variances):.0f} (mean of the runs) |")
    return rows


def moving_table(moving: dict) -> list[str]:
    rows = ["| gain set | case | mean % | max % | output angle phi_2 deg | max abs(w_2) rad/s | psi deg "
            "| joint torque N.m |", "|---|---|---|---|---|---|---|---|"]
    deg = 180.0 / np.pi
    for (_, gs, name), out in moving.items():
        t, c = out.metrics["tracking"], out.columns
        rows.append(f"| {gs} | {name} | {pct(t['mean'])} | {pct(t['max'])} "
                    f"| {deg * c['plant.phi_2'].min():.1f} .. {deg * c['plant.phi_2'].max():.1f} "
                    f"| {np.abs(c['plant.w_2']).max():.2f} | {deg * c['plant.psi'].min():.2f} .. "
                    f"{deg * c['plant.psi'].max():.2f} | {c['plant.tau_J'].min():.2f} .. {c['plant.tau_J'].max():.2f} |")
    return rows


def overrides_table() -> list[str]:
    rows = ["| case | `--set` on top of the nominal overrides |", "|---|---|"]
    rows += [f"| {c.label} | {' '.join(f'`{o}`' for o in c.overrides) or '-'} |" for c in rc.cases()]
    return rows


def markdown(res: dict, moving: dict, seeds: list[int], ci95: CI, seconds: float, args: argparse.Namespace) -> str:
    n_runs = len(res) + len(moving) + len(seeds)
    n_calls = len(rc.STUDIED_SETS) * len(rc.cases()) * 3 + len(moving) + len(seeds)  # a seeds sweep is one call
    lines = [
        "# Robustness of the stiffness controller",
        "",
        "Produced by `.venv/bin/python bench/robustness.py --write-doc` (this file is its output; do not edit by hand): "
        f"{n_runs} simulations in {n_calls} calls of `vsj-cosim run ... --no-plot`, {args.jobs} at a time, {seconds:.0f} s "
        f"on the machine that wrote it, {len(seeds)} random references per case.",
        "",
        "## Set-up",
        "",
        "* Base files: `scenarios/rated_sine.toml` (K_e = 1000 sin(2 pi t) + 2000 N.m/rad), `rated_random.toml` "
        "(mean 2000, variance 10000 (N.m/rad)^2, 2 Hz), `rated_step.toml` (+10 deg crank step from 135 deg at "
        "0.5 s, controller mode crankAngle), 2 s / 1.2 s, T_L = 2 N.m, tau_M = 0.64 N.m, R_e std 0.005 N.m.",
        f"* Nominal = the paper's idealised joint on those files: `{' '.join(rc.NOMINAL)}` (ideal drive, ideal "
        "sensors, no delay, no backlash; the controller reads `plant.theta_R_meas`, equal to theta_R without "
        "backlash). Each case changes one factor from there; the last row changes all realistic ones together.",
        "* Gain sets (`fmu_src/VSJStiffnessController/gain_sets.toml`, docs/controller.md section 5): `paper` "
        "(PID-Tuner style, reproduces Fig. 18 on the ideal drive) and `rated` (tuned for the rated drive, "
        "encoders and 1 sample delay, with the set point slew-limited to the rated crank speed).",
        "* Tracking error |K - K_e| / K_e against the plant's K over the whole run (metrics.json). Random: "
        f"seeds 1..{len(seeds)} (`kref.seed` = s, `dist.seed` = 100 + s), the crank starting at the angle of "
        "K_e(0); mean over the seeds with a 95 % Student-t confidence interval of that mean; max = worst seed. "
        "Step: overshoot, 10-90 % rise, 2 % settling (n/a: not settled by the end of the run).",
        "* Mismatch: the plant (the joint as built) deviates, the controller keeps the nominal model "
        "(`scenarios/robustness/mismatch_sine.toml` is the same set as a sweep).",
        "",
        "## Realised random references",
        "",
        *reference_table(res, seeds),
    ]
    for gs in rc.STUDIED_SETS:
        lines += ["", f"## Gain set `{gs}`", "", *case_table(res, gs, seeds, ci95)]
    lines += [
        "",
        "## Stiffness tracking while the joint moves",
        "",
        "Not in the paper (it holds tau_M at the rated 0.64 N.m): `scenarios/robustness/moving_sine.toml`, the "
        "joint motor torque tau_M = 0.05 + 0.5 sin(2 pi t) N.m swings the link back and forth under the 2 N.m "
        "load while the stiffness follows the sine reference; `nominal` and `realistic` as in the tables above.",
        "",
        *moving_table(moving),
        "",
        "## Overrides of each case",
        "",
        *overrides_table(),
        "",
    ]
    return "\n".join(lines)
