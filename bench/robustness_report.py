"""docs/robustness.md from the runs of bench/robustness.py (no figure or verdict in it is typed by hand)."""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

import robustness_cases as rc
from doc_block import stamp, verdict

CI = Callable[[list[float]], tuple[float, float]]
RPM = 60.0 / (2.0 * math.pi)


@dataclass
class Study:
    res: dict  # (drive label, case index, base[, seed]) -> Outcome
    moving: dict  # ("moving", drive label, tau_L) -> Outcome
    cases: list  # rc.Case
    seeds: list[int]
    derived: dict[str, float]  # the electrical drive's k, R, i_max, w_rated
    n_calls: int


def pct(x: float, digits: int = 2) -> str:
    return "n/a" if x != x else f"{100 * x:.{digits}f}"


def ms(x: float) -> str:
    return "n/a" if x != x else f"{1e3 * x:.0f}"


@dataclass(frozen=True)
class Row:
    """The figures of one case on one drive."""
    sine_mean: float
    sine_max: float
    random_mean: float
    random_half: float  # 95 % CI half-width of the mean over the seeds
    random_worst: float
    overshoot: float  # nan: no step run (mode stiffnessEst)
    settling: float
    speed: float  # max |w_Rm| over the sine and random runs, rad/s at the motor shaft


def row(s: Study, label: str, i: int, ci95: CI) -> Row | None:
    if (label, i, "sine") not in s.res:
        return None
    sine = s.res[(label, i, "sine")]
    rnd = [s.res[(label, i, "random", seed)] for seed in s.seeds]
    mean, half = ci95([r.metrics["tracking"]["mean"] for r in rnd])
    step = s.res.get((label, i, "step"))
    speed = max(float(np.abs(o.columns["plant.w_Rm"]).max()) for o in (sine, *rnd))
    return Row(sine.metrics["tracking"]["mean"], sine.metrics["tracking"]["max"], mean, half,
               max(r.metrics["tracking"]["max"] for r in rnd),
               step.metrics["step"]["overshoot"] if step else math.nan,
               step.metrics["step"]["settling_time"] if step else math.nan, speed)


def verdicts(r: Row, rated_speed: float) -> str:
    return (f"{verdict(r.sine_mean, rc.TARGET_SINE_MEAN)} / {verdict(r.random_mean, rc.TARGET_RANDOM_MEAN)} / "
            f"{verdict(r.speed / rated_speed, rc.TARGET_SPEED_FACTOR)}")


def speed_text(w: float, rated: float) -> str:
    return f"{w * RPM:.0f} ({w / rated:.2f}x)"


def case_table(s: Study, ci95: CI) -> list[str]:
    w_rated = s.derived["w_rated"]
    rows = ["| case | sine mean % | sine max % | random mean % (95 % CI) | random max % (worst seed) "
            "| step overshoot % | step settling ms | motor speed rpm (x rated) | verdict sine / random / speed "
            f"| ideal drive: sine mean % | random mean % | step overshoot % | motor speed rpm (x {w_rated * RPM:.0f}) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, case in enumerate(s.cases):
        b = row(s, "built", i, ci95)
        rated = w_rated * case.speed_scale
        cells = [case.label, pct(b.sine_mean), pct(b.sine_max), f"{pct(b.random_mean)} +- {pct(b.random_half)}",
                 pct(b.random_worst), pct(b.overshoot, 1), ms(b.settling), speed_text(b.speed, rated),
                 verdicts(b, rated)]
        ideal = row(s, "ideal", i, ci95)
        if ideal is None:
            cells += ["-", "-", "-", "-"]
        else:
            cells += [pct(ideal.sine_mean), pct(ideal.random_mean), pct(ideal.overshoot, 1),
                      speed_text(ideal.speed, w_rated)]
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def reference_table(s: Study) -> list[str]:
    rows = ["| seed | realised mean N.m/rad | realised variance (N.m/rad)^2 |", "|---|---|---|"]
    means, variances = [], []
    for seed in s.seeds:
        y = s.res[("built", 0, "random", seed)].columns["kref.y"]
        means.append(float(np.mean(y)))
        variances.append(float(np.var(y)))
        rows.append(f"| {seed} | {means[-1]:.1f} | {variances[-1]:.0f} |")
    rows.append(f"| all {len(s.seeds)} | {np.mean(means):.1f} | {np.mean(variances):.0f} (mean of the runs) |")
    return rows


def moving_table(s: Study) -> list[str]:
    w_rated = s.derived["w_rated"]
    rows = ["| load T_L N.m | drive | mean % | max % | verdict mean < 1 % / speed | output angle phi_2 deg "
            "| max abs(w_2) rad/s | psi deg | joint torque N.m | motor speed rpm (x rated) |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    deg = 180.0 / np.pi
    for tau_l in rc.LOADS_MOVING:
        for label in ("built", "ideal"):
            out = s.moving[("moving", label, tau_l)]
            t, c = out.metrics["tracking"], out.columns
            w = float(np.abs(c["plant.w_Rm"]).max())
            v = (f"{verdict(t['mean'], rc.TARGET_SINE_MEAN)} / {verdict(w / w_rated, rc.TARGET_SPEED_FACTOR)}"
                 if label == "built" else "-")
            rows.append(f"| {tau_l:g} | {'electrical' if label == 'built' else 'ideal'} | {pct(t['mean'])} "
                        f"| {pct(t['max'])} | {v} "
                        f"| {deg * c['plant.phi_2'].min():.1f} .. {deg * c['plant.phi_2'].max():.1f} "
                        f"| {np.abs(c['plant.w_2']).max():.2f} | {deg * c['plant.psi'].min():.2f} .. "
                        f"{deg * c['plant.psi'].max():.2f} | {c['plant.tau_J'].min():.2f} .. {c['plant.tau_J'].max():.2f} "
                        f"| {speed_text(w, w_rated)} |")
    return rows


def overrides_table(s: Study) -> list[str]:
    rows = ["| case | drive | `--set` on top of the base file |", "|---|---|---|"]
    for c in s.cases:
        extra = " (+ the `tau_J_meas -> controller.tau_J` connection)" if c.est else ""
        rows.append(f"| {c.label} | `{c.drive}`{' / `' + rc.IDEAL + '`' if c.ideal else ''} "
                    f"| {' '.join(f'`{o}`' for o in c.overrides) or '-'}{extra} |")
    return rows


def headline(s: Study, ci95: CI) -> list[str]:
    """The nominal row and the counts of met targets, in words, from the same figures as the tables."""
    w_rated = s.derived["w_rated"]
    b, ideal = row(s, "built", 0, ci95), row(s, "ideal", 0, ci95)
    rows = [(c, row(s, "built", i, ci95)) for i, c in enumerate(s.cases)]
    met_sine = sum(r.sine_mean <= rc.TARGET_SINE_MEAN for _c, r in rows)
    met_random = sum(r.random_mean <= rc.TARGET_RANDOM_MEAN for _c, r in rows)
    ideal_speeds = [r.speed for i in range(len(s.cases)) if (r := row(s, "ideal", i, ci95)) is not None]
    w_no_load = rc.plant_default("adjMotor.w_noLoad")  # rad/s at the motor shaft (motor-shaft reading)
    moving_ideal = max(float(np.abs(o.columns["plant.w_Rm"]).max()) for k, o in s.moving.items() if k[1] == "ideal")
    return [
        f"* The joint as built (the first row): sine {pct(b.sine_mean)} % mean "
        f"({verdict(b.sine_mean, rc.TARGET_SINE_MEAN)}: target < {pct(rc.TARGET_SINE_MEAN, 0)} %), random "
        f"{pct(b.random_mean)} +- {pct(b.random_half)} % ({verdict(b.random_mean, rc.TARGET_RANDOM_MEAN)}: target "
        f"< {pct(rc.TARGET_RANDOM_MEAN, 0)} %), motor speed at most {speed_text(b.speed, w_rated)} of the rated "
        f"{w_rated * RPM:.0f} rpm ({verdict(b.speed / w_rated, rc.TARGET_SPEED_FACTOR)}: target <= {rc.TARGET_SPEED_FACTOR:g}x). "
        f"On the ideal drive the same row tracks {pct(ideal.sine_mean)} % / {pct(ideal.random_mean)} % with the "
        f"motor at up to {speed_text(ideal.speed, w_rated)}.",
        f"* Of {len(rows)} rows on the electrical drive, the sine target is met in {met_sine} and the random "
        f"target in {met_random}. The ideal drive's motor reaches up to {speed_text(max(ideal_speeds), w_rated)} "
        f"in the table and {speed_text(moving_ideal, w_rated)} with the joint moving; "
        + (f"above the {w_no_load * RPM:.0f} rpm no-load speed of the DC geared motor of Table 1, which it cannot "
           "deliver: the ideal-drive column is no evidence for the joint as built."
           if max(*ideal_speeds, moving_ideal) > w_no_load else
           f"within the {w_no_load * RPM:.0f} rpm no-load speed of the DC geared motor of Table 1."),
    ]


def markdown(s: Study, ci95: CI, seconds: float, args: argparse.Namespace) -> str:
    n_runs = len(s.res) + len(s.moving) + len(s.seeds)
    d = s.derived
    lines = [
        "# Robustness of the stiffness controller on the joint as built",
        "",
        "Produced by `.venv/bin/python bench/robustness.py --write-doc` (this file is its output; do not edit by "
        f"hand): {n_runs} simulations in {s.n_calls} calls of `vsj-cosim run ... --no-plot`, {args.jobs} at a "
        f"time, {seconds:.0f} s; {stamp()}; {len(s.seeds)} random references per case.",
        "",
        "## Headline",
        "",
        *headline(s, ci95),
        "",
        "## Set-up",
        "",
        "* Base: the shipped `scenarios/rated_sine.toml` (K_e = 1000 sin(2 pi t) + 2000 N.m/rad, 2 s), "
        "`rated_random.toml` (mean 2000, variance 10000 (N.m/rad)^2, 2 Hz, 2 s) and `rated_step.toml` (+10 deg "
        "crank step from 135 deg at 0.5 s, mode crankAngle, 1.2 s) as shipped: the joint as built (issue 21). "
        f"The electrical adjustment drive (`{rc.ELECTRICAL}`) with the rating read at the motor shaft (k = "
        f"{d['k']:.4f} N.m/A, R = {d['R']:.4f} Ohm, current limit {d['i_max']:.3f} A, derived from Table 1 by the "
        "FMU; docs/model.md section 2a), the spring reaction and the kinematic friction lever (the FMU's "
        "defaults), encoders (2048 counts per motor revolution, 16384 for psi), one sample of delay, the set "
        "point slew-limited to the rated crank speed, gain set `rated`; T_L = 2 N.m, tau_M = 0.64 N.m, R_e "
        "std 0.005 N.m. Each case changes one factor from there; the last row changes several together.",
        f"* Beside each row the same case on the paper's ideal drive (`{rc.IDEAL}`, an unlimited torque source, "
        "Eq. 30), everything else equal. Rows of the drive itself (its reading, the torque-envelope model, the "
        "supply) have no ideal-drive value.",
        "* Only the gain set `rated` (the shipped files' gains, tuned on the torque-envelope drive, "
        "docs/controller.md section 5.3): the `paper` and `ideal-fast` sets belong to the ideal drive with ideal "
        "sensors (paper_*.toml, mismatch_sine.toml), and the study stays within a few minutes on 2 shared cores.",
        "* Tracking error |K - K_e| / K_e against the plant's K over the whole run (metrics.json). Random: "
        f"seeds 1..{len(s.seeds)} (`kref.seed` = s, `dist.seed` = 100 + s), the crank starting at the angle of "
        "K_e(0); mean over the seeds with a 95 % Student-t confidence interval of that mean (with "
        f"{len(s.seeds)} seeds the interval is wide: `--seeds N` narrows it); max = worst seed. Step: overshoot, "
        "2 % settling (n/a: not settled by the end of the run, or no step run: mode stiffnessEst has no crank "
        "angle mode).",
        "* Motor speed: max |w_Rm| at the adjustment motor shaft over the sine and random runs, as a multiple "
        f"of the rated speed at the motor shaft ({d['w_rated'] * RPM:.0f} rpm; with the rating read at the gearbox "
        f"output, {rc.plant_default('adjGear.ratio'):g} times that).",
        f"* Verdicts, computed from the figures: issue 21's targets for the joint as built, sine mean < "
        f"{pct(rc.TARGET_SINE_MEAN, 0)} %, random mean < {pct(rc.TARGET_RANDOM_MEAN, 0)} %, motor speed <= "
        f"{rc.TARGET_SPEED_FACTOR:g}x rated; `met` or `missed` each (the random verdict on the mean over the "
        "seeds, not on its interval).",
        "* Torque sensor rows: mode `stiffnessEst` (the only mode that reads tau_J) on copies of the sine and "
        "random files with `plant.tau_J_meas` wired to `controller.tau_J`; the other modes do not read the "
        f"torque sensor, so its offset and noise cannot change their figures. {rc.TAU_SENSOR_ERROR:g} N.m is "
        "issue 21's example and the controller's est.sigma default.",
        "* Mismatch: the plant (the joint as built) deviates, the controller keeps the nominal model "
        "(`scenarios/robustness/mismatch_sine.toml` is the same set as a sweep on the ideal drive).",
        "* Supply -10 %: adjMotor.V = 10.8 V with k and R stated at the values derived for 12 V; left at 0 the "
        "FMU would derive k = V / no-load speed from the lower V, i.e. another motor with the same rating.",
        "",
        "## Cases",
        "",
        *case_table(s, ci95),
        "",
        "## Realised random references",
        "",
        *reference_table(s),
        "",
        "## Stiffness tracking while the joint moves, loads 0-20 N.m",
        "",
        "Not in the paper (it holds tau_M at the rated 0.64 N.m): `scenarios/robustness/moving_sine.toml` with "
        "the base's drive, sensors and gains; the joint motor torque tau_M = T_L / (N eta) + 0.5 sin(2 pi t) N.m "
        "(the holding torque of the load through the 50:1 reducer at 80 %, plus a swing) moves the link back "
        "and forth under the load T_L while the stiffness follows the sine reference.",
        "",
        *moving_table(s),
        "",
        "## Overrides of each case",
        "",
        *overrides_table(s),
        "",
    ]
    return "\n".join(lines)
