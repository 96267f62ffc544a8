"""Issue 23's table for the shipped controller configurations, nominal-tuned beside robust (docs/controller.md 7.6).

    .venv/bin/python bench/robust_figures.py [--write-doc] [--mc 24] [--seed 3]

Columns: the nominal-only tuning (scenarios/rated_*_best_nominal.toml: stiffnessFF, tuned on the joint before
issue 21 and run on it, as shipped), the same gains carried over to the joint as built by the controller's drive
model (docs/controller.md 7.7; mode stiffnessFF, no estimate: `carried_over()`, overrides of rated_*_best) and the
robust configuration (scenarios/rated_*_best.toml: the joint as built). Rows: issue 23's cases, each a `--set` override of the file as it is, and the Monte Carlo p95 of
`vsj-cosim run rated_sine_best_uncertain --monte-carlo N --seed S` (for the nominal column: the same
[uncertainty] section on rated_sine_best_nominal's controller and joint). Every figure is the mean of
|K - K_ref| / K_ref over the run (the scenarios' tracking metric); each row's bound is issue 23's and the
verdict is computed from the figure; the last column repeats the robust one with the clamp friction changed by
k 1e-9 of itself (k = 1 .. JITTER), which no measurement could tell apart: the spread of those runs is how far a
single 2 s mean can be trusted (the clamp's stick-slip makes it chaotic). Every run is one in-process master run (vsj_cosim.master.run.run_scenario).
With --write-doc the table replaces the block robust-table of docs/controller.md.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402

import robust_best  # noqa: E402
from doc_block import load_note, write_block  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.study.metrics import tracking  # noqa: E402
from vsj_cosim.study.montecarlo import draw_samples  # noqa: E402
from vsj_cosim.system.scenario import Scenario, load_scenario  # noqa: E402

SCEN = ROOT / "scenarios"
DOC = ROOT / "docs" / "controller.md"
DEG = math.pi / 180.0
E0, D0, J0 = 206e9, 3e-3, 3e-6  # the controller's model (Table 2) and J_R (Table 5): the FMUs' defaults
F0 = 0.1                         # the clamp's friction coefficient (Table 2 of the paper): VSJPlant's default
# The 2 s means are chaotic: the clamp's stick-slip turns a change far below anything measurable into a different
# sequence of sticks. The robust column is repeated with clamp.f changed by k * 1e-9 of itself (k = 1 .. JITTER),
# so that each verdict says how much it can be trusted.
JITTER = 8


def jittered(k: int) -> tuple[str, ...]:
    """The override of the k-th indistinguishable run (k = 0: the file as it is)."""
    return (f"plant.clamp.f={F0 * (1 + k * 1e-9)!r}",) if k else ()


@dataclass(frozen=True)
class Row:
    label: str
    refs: tuple[str, ...]          # "sine", "random"
    sets: tuple[str, ...]          # --set overrides on top of the file
    bound: float                   # issue 23's bound on the mean error
    probe_start: bool = False      # the random reference's crank start moved to K_ref(0) (another seed)


def model(e: float, d: float) -> tuple[str, ...]:
    return (f"controller.spring.E={E0 * (1 + e)!r}", f"controller.spring.d_T={D0 * (1 + d)!r}")


ROWS = [
    Row("nominal", ("sine",), (), 0.0015),
    Row("nominal", ("random",), (), 0.0025),
    Row("unseen: sine 0.5 Hz", ("sine",), ("kref.frequency=0.5",), 0.002),
    Row("unseen: sine 1.5 Hz", ("sine",), ("kref.frequency=1.5",), 0.002),
    Row("unseen: sine amplitude 500 N.m/rad", ("sine",), ("kref.amplitude=500.0",), 0.002),
    Row("unseen: sine offset 1500 N.m/rad (down to 500)", ("sine",), ("kref.offset=1500.0",), 0.002, probe_start=True),
    Row("unseen: sine offset 2500 N.m/rad (up to 3500)", ("sine",), ("kref.offset=2500.0",), 0.002, probe_start=True),
    Row("unseen: sine, R_e seed 8", ("sine",), ("dist.seed=8",), 0.002),
    Row("unseen: random, K_ref seed 3", ("random",), ("kref.seed=3",), 0.005, probe_start=True),
    Row("unseen: random, K_ref seed 11", ("random",), ("kref.seed=11",), 0.005, probe_start=True),
    Row("unseen: random, R_e seed 11", ("random",), ("dist.seed=11",), 0.005),
    *(Row(f"controller model E {e:+.0%}, d_T {d:+.0%}", ("sine", "random"), model(e, d), 0.005)
      for e, d in ((0.02, 0.01), (-0.02, -0.01), (0.02, -0.01), (-0.02, 0.01))),
    Row("drive inertia J_R x0.5", ("sine", "random"), (f"plant.adjMotor.J={0.5 * J0!r}",), 0.005),
    Row("drive inertia J_R x2", ("sine", "random"), (f"plant.adjMotor.J={2 * J0!r}",), 0.005),
    Row("backlash 0.5 deg", ("sine", "random"), (f"plant.adjGear.backlash={0.5 * DEG!r}",), 0.01),
    Row("torque sensor 0.05 N.m offset + 0.05 N.m rms noise", ("sine", "random"),
        ("plant.tauSensor.offset=0.05", "plant.tauSensor.noise=0.05"), 0.01),
]


def carried_over() -> tuple[str, ...]:
    """The nominal-only gains carried over to the joint as built by the controller's drive model (docs/controller.md
    7.7: scaled for the apparent inertia, lag compensation, reaction and lever), in mode stiffnessFF: no estimate."""
    ctl = {**robust_best.derived_start(), "ff.currentLoopBandwidth": robust_best.F_CURRENT, "ff.reaction": "true",
           "ff.lever": "kinematic", "mode": "stiffnessFF"}
    return tuple(f"controller.{k}={v!r}" if isinstance(v, float) else f"controller.{k}={v}" for k, v in ctl.items())


# column -> (scenario pattern, overrides on top of it)
CONFIGS: dict[str, tuple[str, tuple[str, ...]]] = {
    "nominal-tuned (rated_*_best_nominal, its own joint)": ("rated_{ref}_best_nominal", ()),
    "nominal-tuned carried over (7.7), stiffnessFF, joint as built": ("rated_{ref}_best", carried_over()),
    "robust (rated_*_best)": ("rated_{ref}_best", ()),
}


def mean_error(sc: Scenario) -> float:
    r = run_scenario(sc, log=lambda _m: None)
    return tracking(r.time, r.values["plant.K"], r.values["kref.y"], r.time[0])["mean"]


def start_at_reference(path: Path, sets: list[str]) -> list[str]:
    """The crank (plant and the controller's first reading) started at the feed-forward angle of K_ref(0), read
    from a one-step run, as the shipped random file starts at that of its own seed."""
    sc = load_scenario(path, sets)
    sc = sc.with_experiment(stop_time=sc.experiment.step,
                            record=list(dict.fromkeys([*sc.experiment.record, "controller.theta_R_ref"])))
    angle = float(run_scenario(sc, log=lambda _m: None).values["controller.theta_R_ref"][0])
    return [*sets, f"plant.theta_R_start={angle!r}", f"controller.theta_R={angle!r}"]


def case(name: str, row: Row, extra: tuple[str, ...] = ()) -> float:
    path = SCEN / f"{name}.toml"
    sets = [*extra, *row.sets]
    if row.probe_start:
        sets = start_at_reference(path, sets)
    return mean_error(load_scenario(path, sets))


def monte_carlo(uncertain: Path, controller_of: Path | None, n: int, seed: int,
                extra: tuple[str, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """p95 of the mean error over n samples of `uncertain`'s [uncertainty], as run --monte-carlo draws them; with
    `controller_of`, its controller parameters and plant parameters replace the file's (same samples); `extra`:
    overrides of the file."""
    sc = load_scenario(uncertain, list(extra))
    if controller_of is not None:
        other = load_scenario(controller_of)
        for inst in ("controller", "plant"):
            sc.system.instances[inst].parameters.update(other.system.instances[inst].parameters)
        sc = sc.with_system(connections=other.system.connections)
    samples = [s for s in draw_samples(sc, n, seed) if s.scenario is not None]
    values = np.array([mean_error(s.scenario) for s in samples])
    motor_shaft = np.array([int(s.values["plant.adjMotor.ratingAt"]) == 1 for s in samples])
    return values, motor_shaft


def pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def table(n_mc: int, seed: int) -> list[str]:
    heads = [*CONFIGS, f"robust, clamp.f x (1 + k 1e-9), k = 0 .. {JITTER}: median [min - max], runs met"]
    lines = ["| case | reference | issue 23's bound | " + " | ".join(heads) + " |", "|---|---|---|" + "---|" * len(heads)]
    for row in ROWS:
        for ref in row.refs:
            cells = []
            for pattern, extra in CONFIGS.values():
                v = case(pattern.format(ref=ref), row, extra)
                cells.append(f"{pct(v)} ({'met' if v < row.bound else 'missed'})")
            # v is now the robust configuration's (CONFIGS' last): its run k = 0
            spread = [v, *(case(f"rated_{ref}_best", row, jittered(k)) for k in range(1, JITTER + 1))]
            cells.append(f"{pct(float(np.median(spread)))} [{pct(min(spread))} - {pct(max(spread))}], "
                         f"{sum(x < row.bound for x in spread)} of {len(spread)}")
            lines.append(f"| {row.label} | {ref} | < {pct(row.bound)} | " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    runs = [monte_carlo(SCEN / "rated_sine_best_uncertain.toml", SCEN / "rated_sine_best_nominal.toml", n_mc, seed),
            monte_carlo(SCEN / "rated_sine_best_uncertain.toml", None, n_mc, seed, carried_over()),
            monte_carlo(SCEN / "rated_sine_best_uncertain.toml", None, n_mc, seed)]
    shaft = runs[-1][1]
    what = f"{n_mc} samples, seed {seed}, rated_sine_best_uncertain's [uncertainty]"
    for label, pick, q, bound in (
            (f"Monte Carlo p95 ({what})", lambda v, m: v, 95.0, 0.01),
            ("Monte Carlo p50 (the same samples)", lambda v, m: v, 50.0, None),
            (f"Monte Carlo p95 of the {int(shaft.sum())} samples with the rating read at the motor shaft",
             lambda v, m: v[m], 95.0, 0.01)):
        vals = [float(np.percentile(pick(v, m), q)) for v, m in runs]
        cells = [pct(x) + (f" ({'met' if x < bound else 'missed'})" if bound else "") for x in vals] + ["-"]
        lines.append(f"| {label} | sine | {'< 1 %' if bound else '-'} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write-doc", action="store_true", help="rewrite the block robust-table of docs/controller.md")
    ap.add_argument("--mc", type=int, default=24, help="Monte Carlo samples (default 24, as issue 23)")
    ap.add_argument("--seed", type=int, default=3, help="Monte Carlo seed (default 3)")
    args = ap.parse_args()
    lines = table(args.mc, args.seed)
    lines += ["", load_note() + "."]
    if args.write_doc:
        write_block("robust-table", "\n".join(lines), "python bench/robust_figures.py " + " ".join(sys.argv[1:]), DOC)
    return 0


if __name__ == "__main__":
    sys.exit(main())
