"""The README's table of headline figures, made by running each scenario through the command line.

    python bench/headline.py [--write-doc]

Each row's figures are read back from that run's metrics.json; the table is printed, and with --write-doc it
replaces the block `headline` of README.md, stamped with the time, the commit and the machine's load. Nothing
in the table is typed by hand: change a row's scenario or its text here, never the README.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_block import write_block  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CLI = shutil.which("vsj-cosim", path=str(Path(sys.executable).parent)) or shutil.which("vsj-cosim")

# (scenario, what it is: as the README shows it). "reproduced" only where the figure follows from the paper's
# data alone; "calibrated" where parameters were fitted to the very figure.
ROWS = [
    ("paper_sine", (), "Fig. 19a on the paper's idealised joint (ideal drive; `ideal-fast` gains, this project's "
                       "tuning: the paper publishes none)"),
    ("paper_step", (), "Fig. 18, **calibrated**: the `paper` gains were fitted (bench/pid_tuner.py) to its three "
                       "numbers on this 10 deg step, so agreement is by construction"),
    ("paper_step", ("--set", "cmd.stepHeight=0.03490658503988659"), "the same gains on a 2 deg step"),
    ("paper_step", ("--set", "cmd.stepHeight=-0.17453292519943295"), "the same gains on a -10 deg step"),
    ("paper_open_loop", (), "Figs. 14-16, fixed stiffness: the final speed is **derived** from Eq. 30's steady "
                            "state, not printed in the paper"),
    ("rated_sine", (), "the joint as built (electrical drive, rating read at the motor shaft, spring reaction, "
                       "kinematic friction lever), `rated` gains (tuned before these, not re-tuned)"),
    ("rated_sine", ("--set", "plant.adjMotor.ratingAt=gearboxOutput"), "the same, the rating read at the gearbox "
                                                                       "output (torque and speed)"),
    ("rated_sine", ("--set", "plant.adjMotor.drive=rated"), "the torque-envelope drive (no armature, no current "
                                                            "loop)"),
    ("rated_random", (), "the joint as built, seeded random reference"),
    ("rated_random", ("--set", "plant.adjMotor.ratingAt=gearboxOutput"), "the same, the rating at the gearbox "
                                                                         "output"),
    ("rated_stiffness_step", (), "a stiffness step 1500 -> 2500 N.m/rad on the joint as built, started by "
                                 "`plant.K_start = 1500`; the rise is the drive's speed limit"),
    ("rated_sine_best_nominal", (), "nominal-only tuning on the joint before issue 21 (rated drive, no spring reaction, lever L3: stated in the "
                            "file), mode tuned by `vsj-cosim tune`"),
    ("rated_random_best_nominal", (), "the same on the random reference"),
    ("rated_sine_best", (), "the robust configuration of issue 23 (stiffnessEst, torque sensor wired) on the joint as built"),
    ("rated_random_best", (), "the same on the random reference"),
]
# (scenario, what): run with --monte-carlo MC_SAMPLES --seed MC_SEED over the scenario's [uncertainty]
MONTE_CARLO = [
    ("rated_sine_uncertain", "rated_sine over what the evidence leaves open (`[uncertainty]`: drive rating "
                             "reading, J_R, clamp friction, backlash, the spring bar off the controller's model)"),
    ("rated_random_uncertain", "the same on the random reference"),
    ("rated_sine_best_uncertain", "the robust configuration (rated_sine_best) under rated_sine_uncertain's "
                                  "`[uncertainty]` plus the torque sensor's offset and noise"),
]
MC_SAMPLES, MC_SEED = 24, 3


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _ms(x: float | None, missing: str = "n/a") -> str:
    return missing if x is None else f"{1e3 * x:.3g} ms"


def _figures(metric: dict) -> tuple[str, str]:
    """(ours, the paper's) for one metric of metrics.json."""
    v, paper = metric["values"], metric.get("paper") or {}
    if metric["kind"] == "tracking":
        ours = f"mean {_pct(v['mean'])}, max {_pct(v['max'])}"
        theirs = ", ".join(f"{k} {p}" for k, p in paper.items())
    elif metric["kind"] == "step":
        ours = f"{_pct(v['overshoot'])} / {_ms(v['rise_time'])} / {_ms(v['settling_time'], 'not settled')}"
        theirs = (f"{_pct(paper['overshoot'])} / {1e3 * paper['rise_time']:.3g} ms / "
                  f"{1e3 * paper['settling_time']:.3g} ms") if paper else ""
    else:
        ours, theirs = ", ".join(f"{k} {x:.4g}" for k, x in v.items()), ""
    return ours, theirs


def run(name: str, work: Path, *extra: str, result: str = "metrics.json") -> dict:
    out = work / name
    out.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([CLI, "run", name, "--no-plot", "--quiet", *extra, "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    if result == "metrics.json" and (out / "summary.json").is_file():  # a sweep: its combinations' first metric
        combos = json.loads((out / "summary.json").read_text())["combinations"]
        return {"sweep": [(c["label"], c["metrics"][0]) for c in combos]}
    return json.loads((out / result).read_text())


def _monte_carlo_figures(data: dict) -> str:
    """The first metric's mean over the samples (the tracking mean), with its spread."""
    name = next(k for k in data["metrics"] if k.endswith(".mean"))
    st = data["metrics"][name]
    return (f"mean over {st['n']} samples {_pct(st['mean'])} (p50 {_pct(st['p50'])}, p95 {_pct(st['p95'])}; "
            f"ci95 of the mean {_pct(st['ci95'][0])}-{_pct(st['ci95'][1])})")


def table(work: Path) -> str:
    lines = ["| command | what | result | paper |", "|---|---|---|---|"]
    for k, (name, extra, what) in enumerate(ROWS):
        data = run(name, work / str(k), *extra)
        if "sweep" in data:
            first = data["sweep"][0][1]
            q = next(iter(first["values"]))
            ours = f"{first['name']} ({q}): " + "; ".join(f"{label}: {m['values'][q]:.4g}" for label, m in data["sweep"])
            lines.append(f"| `vsj-cosim run {' '.join([name, *extra])}` | {what} | {ours} | |")
            continue
        ours, theirs = _figures(data["metrics"][0])
        verdict = data["metrics"][0].get("pass", {})
        if verdict:
            ours += "; " + ", ".join(f"bound {q}: {'pass' if ok else 'FAIL'}" for q, ok in verdict.items())
        lines.append(f"| `vsj-cosim run {' '.join([name, *extra])}` | {what} | {ours} | {theirs} |")
    mc = ("--monte-carlo", str(MC_SAMPLES), "--seed", str(MC_SEED))
    for name, what in MONTE_CARLO:
        data = run(name, work, *mc, result="montecarlo.json")
        lines.append(f"| `vsj-cosim run {name} {' '.join(mc)}` | {what} | {_monte_carlo_figures(data)} | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-doc", action="store_true", help="replace the headline block of README.md")
    args = parser.parse_args(argv)
    if CLI is None:
        parser.error("vsj-cosim is not on PATH: run this with the project's venv python (.venv/bin/python)")
    work = Path(tempfile.mkdtemp(prefix="vsj-headline-"))
    try:
        text = table(work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(text)
    if args.write_doc:
        write_block("headline", text, "python bench/headline.py --write-doc", doc=README)
    return 0


if __name__ == "__main__":
    sys.exit(main())
