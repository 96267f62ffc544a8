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
    ("paper_sine", "Fig. 19a on the paper's idealised joint (ideal drive; `ideal-fast` gains, this project's tuning: "
                   "the paper publishes none)"),
    ("paper_step", "Fig. 18, **calibrated**: the `paper` gains were fitted to its three numbers "
                   "(bench/pid_tuner.py), so agreement is by construction"),
    ("rated_sine", "the joint as built, `rated` gains"),
    ("rated_random", "the joint as built, seeded random reference"),
    ("rated_sine_best", "the joint as built, mode tuned by `vsj-cosim tune`"),
    ("rated_random_best", "the same on the random reference"),
]
# (scenario, what): run with --monte-carlo MC_SAMPLES --seed MC_SEED over the scenario's [uncertainty]
MONTE_CARLO = [
    ("rated_sine_uncertain", "rated_sine over what the evidence leaves open (`[uncertainty]`: drive rating "
                             "reading, J_R, clamp friction, backlash, the spring bar off the controller's model)"),
    ("rated_random_uncertain", "the same on the random reference"),
]
MC_SAMPLES, MC_SEED = 24, 3


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _figures(metric: dict) -> tuple[str, str]:
    """(ours, the paper's) for one metric of metrics.json."""
    v, paper = metric["values"], metric.get("paper") or {}
    if metric["kind"] == "tracking":
        ours = f"mean {_pct(v['mean'])}, max {_pct(v['max'])}"
        theirs = ", ".join(f"{k} {p}" for k, p in paper.items())
    elif metric["kind"] == "step":
        ours = f"{_pct(v['overshoot'])} / {1e3 * v['rise_time']:.3g} ms / {1e3 * v['settling_time']:.3g} ms"
        theirs = (f"{_pct(paper['overshoot'])} / {1e3 * paper['rise_time']:.3g} ms / "
                  f"{1e3 * paper['settling_time']:.3g} ms") if paper else ""
    else:
        ours, theirs = ", ".join(f"{k} {x:.4g}" for k, x in v.items()), ""
    return ours, theirs


def run(name: str, work: Path, *extra: str, result: str = "metrics.json") -> dict:
    out = work / name
    subprocess.run([CLI, "run", name, "--no-plot", "--quiet", *extra, "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return json.loads((out / result).read_text())


def _monte_carlo_figures(data: dict) -> str:
    """The first metric's mean over the samples (the tracking mean), with its spread."""
    name = next(k for k in data["metrics"] if k.endswith(".mean"))
    st = data["metrics"][name]
    return (f"mean over {st['n']} samples {_pct(st['mean'])} (p50 {_pct(st['p50'])}, p95 {_pct(st['p95'])}; "
            f"ci95 of the mean {_pct(st['ci95'][0])}-{_pct(st['ci95'][1])})")


def table(work: Path) -> str:
    lines = ["| command | what | result | paper |", "|---|---|---|---|"]
    for name, what in ROWS:
        data = run(name, work)
        ours, theirs = _figures(data["metrics"][0])
        lines.append(f"| `vsj-cosim run {name}` | {what} | {ours} | {theirs} |")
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
