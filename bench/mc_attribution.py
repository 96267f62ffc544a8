"""Which uncertainty of the joint as built costs the Monte Carlo bound (issue 23): p95 of the tracking error of
rated_sine_best_uncertain with every [uncertainty] entry, with each entry alone, and with all but one.

    .venv/bin/python bench/mc_attribution.py [--mc 24] [--seed 3] [--jobs 2] [--scenario rated_sine_best_uncertain]
                                              [--write-doc]

The samples are those of `vsj-cosim run rated_sine_best_uncertain --monte-carlo N --seed S`: each entry draws
from its own seeded stream (vsj_cosim.study.montecarlo), so removing an entry leaves the others' draws as
they were and the rows differ only in the entries they keep; a removed entry takes the file's nominal value.
"All but X" is what the p95 would be if X were measured on the joint; "X alone" what X costs by itself.
Every figure is the mean of |K - K_ref| / K_ref over the run (the scenarios' tracking metric), run by the
master's compiled loop in a local sweep (vsj_cosim.study.sweep). Beside them: the nominal joint against its
backlash, and the two readings of the drive's rating with the torque each needs. With --write-doc the table replaces the
block mc-attribution of docs/controller.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402

from doc_block import load_note, write_block  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.study.metrics import tracking  # noqa: E402
from vsj_cosim.study.montecarlo import draw_samples  # noqa: E402
from vsj_cosim.study.sweep import run_sweep  # noqa: E402
from vsj_cosim.system.scenario import Scenario, load_scenario  # noqa: E402

DOC = ROOT / "docs" / "controller.md"
BOUND = 0.01  # issue 23: p95 of the tracking error < 1 %


def mean_error(_index, _label, _scenario, result, error) -> float:
    """A worker's summary of one sample: its tracking error (NaN for a run that did not end)."""
    if result is None or error:
        return float("nan")
    return float(tracking(result.time, result.values["plant.K"], result.values["kref.y"], result.time[0])["mean"])


def errors(sc: Scenario, keep: list[str], n: int, seed: int, jobs: int) -> np.ndarray:
    """The tracking error of each of n samples of sc's [uncertainty] restricted to `keep`."""
    restricted = sc.with_study(uncertainty={k: v for k, v in sc.study.uncertainty.items() if k in keep})
    samples = draw_samples(restricted, n, seed)
    runs = run_sweep([(s.label, s.scenario) for s in samples if s.scenario is not None], jobs=jobs, finish=mean_error)
    return np.array([r.result for r in runs])


def p95(values: np.ndarray) -> float:
    return float(np.percentile(values[np.isfinite(values)], 95.0))


def pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def table(sc: Scenario, n: int, seed: int, jobs: int) -> list[str]:
    entries = list(sc.study.uncertainty)
    every = errors(sc, entries, n, seed, jobs)
    lines = [f"{n} samples, seed {seed}, the [uncertainty] of {sc.name}: p95 of the tracking error with every entry "
             f"{pct(p95(every))} (p50 {pct(float(np.nanmedian(every)))}; issue 23's bound < 1 %, "
             f"{'met' if p95(every) < BOUND else 'missed'}).", "",
             "| entry | p95 with this entry alone | p95 with every entry but this (it measured) |", "|---|---|---|"]
    alone_of = {}
    for key in entries:
        alone_of[key] = alone = p95(errors(sc, [key], n, seed, jobs))
        others = p95(errors(sc, [k for k in entries if k != key], n, seed, jobs))
        lines.append(f"| `{key}` | {pct(alone)} ({'met' if alone < BOUND else 'missed'}) | {pct(others)} "
                     f"({'met' if others < BOUND else 'missed'}) |")
        print(lines[-1], flush=True)
    two = sorted(entries, key=alone_of.__getitem__)[-2:]
    rest = p95(errors(sc, [k for k in entries if k not in two], n, seed, jobs))
    lines.append(f"| every entry but the two costliest alone ({', '.join(f'`{k}`' for k in two)}) | - | {pct(rest)} "
                 f"({'met' if rest < BOUND else 'missed'}) |")
    return lines


VARIANTS = {  # how the controller treats the gear's backlash (docs/controller.md 7.8)
    "not modelled": ["controller.est.backlash=false", "controller.adjGear.backlash=0"],
    "told the true backlash": ["controller.est.backlash=false", "controller.adjGear.backlash={b!r}"],
    "estimating it from 0": ["controller.est.backlash=true", "controller.adjGear.backlash=0"],
}


def backlash_rows(jobs: int) -> list[str]:
    """The nominal joint (no uncertainty drawn) at backlash 0 .. 2 deg, the controller not modelling it, told it,
    or estimating it: where the 1 % bound is crossed, and what the model of the play recovers."""
    degrees = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0]
    lines = ["", "The same controller on the nominal joint with the gear's backlash set (no other entry drawn): the "
             "tracking error against backlash, the controller not modelling the play, told its true width, or "
             "estimating it from the torque sensor starting from none.", "",
             "| reference | controller | " + " | ".join(f"{b:g} deg" for b in degrees) + " |",
             "|---|---|" + "---|" * len(degrees)]
    for ref in ("sine", "random"):
        for variant, sets in VARIANTS.items():
            combos = [(f"{b:g} deg", load_scenario(ROOT / "scenarios" / f"rated_{ref}_best.toml",
                                                    [f"plant.adjGear.backlash={b * np.pi / 180.0!r}",
                                                     *(x.format(b=b * np.pi / 180.0) for x in sets)]))
                      for b in degrees]
            runs = run_sweep(combos, jobs=jobs, finish=mean_error)
            lines.append(f"| {ref} | {variant} | " + " | ".join(pct(r.result) for r in runs) + " |")
            print(lines[-1], flush=True)
    return lines


def reading_rows() -> list[str]:
    """Why the gearbox-output reading of the rating is out of any controller's reach: the motor torque that the
    shaft-reading joint uses to track, against the most the drive can deliver under the other reading (the peak of
    its own envelope tau_Rm_max / tau_Rm_min over the run: the plant's figure, not re-derived here)."""
    lines = ["", "The rating's reading (`plant.adjMotor.ratingAt`, docs/model.md 2a) on the nominal joint of "
             "rated_*_best: the motor torque the shaft-reading run uses to track, against the most the drive can "
             "deliver when the rating is read at the gearbox output.", "",
             "| reference | tracking, rating at the motor shaft | tracking, at the gearbox output | drive saturated, "
             "at the gearbox output | peak motor torque used, shaft reading | most the drive delivers, gearbox "
             "reading | samples of the shaft-reading run needing more than that |", "|---|---|---|---|---|---|---|"]
    for ref in ("sine", "random"):
        runs = {}
        for at in ("motorShaft", "gearboxOutput"):
            sc = load_scenario(ROOT / "scenarios" / f"rated_{ref}_best.toml", [f"plant.adjMotor.ratingAt={at}"])
            sc = sc.with_experiment(record=[*sc.experiment.record, "plant.tau_Rm", "plant.tau_Rm_max",
                                            "plant.tau_Rm_min", "plant.drive_saturated"])
            r = run_scenario(sc, log=lambda _m: None)
            if r.status != "complete":
                raise SystemExit(f"rated_{ref}_best with ratingAt={at}: {r.error}")
            runs[at] = (r.values, tracking(r.time, r.values["plant.K"], r.values["kref.y"], r.time[0])["mean"])
        (shaft, e_shaft), (gear, e_gear) = runs["motorShaft"], runs["gearboxOutput"]
        cap = max(float(np.max(gear["plant.tau_Rm_max"])), -float(np.min(gear["plant.tau_Rm_min"])))
        used = np.abs(shaft["plant.tau_Rm"])
        lines.append(f"| {ref} | {pct(e_shaft)} | {pct(e_gear)} | {pct(float(np.mean(gear['plant.drive_saturated'])))} "
                     f"of the samples | {float(np.max(used)):.3g} N.m | {cap:.3g} N.m | {pct(float(np.mean(used > cap)))} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="rated_sine_best_uncertain")
    ap.add_argument("--mc", type=int, default=24, help="Monte Carlo samples (default 24, as issue 23)")
    ap.add_argument("--seed", type=int, default=3, help="Monte Carlo seed (default 3)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--write-doc", action="store_true", help="rewrite the block mc-attribution of docs/controller.md")
    args = ap.parse_args()
    sc = load_scenario(ROOT / "scenarios" / f"{args.scenario}.toml")
    lines = table(sc, args.mc, args.seed, args.jobs) + backlash_rows(args.jobs) + reading_rows()
    lines += ["", load_note() + "."]
    print("\n".join(lines))
    if args.write_doc:
        write_block("mc-attribution", "\n".join(lines), "python bench/mc_attribution.py " + " ".join(sys.argv[1:]), DOC)
    return 0


if __name__ == "__main__":
    sys.exit(main())
