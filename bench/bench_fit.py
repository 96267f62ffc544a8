#!/usr/bin/env python3
"""`vsj-cosim fit` measured: a 4-parameter fit of a 2 s recording (the issue's target: under a minute on 2 cores).

    python bench/bench_fit.py                  # 3 repeats with --jobs 2 and 3 with --jobs 1, medians
    python bench/bench_fit.py --write-doc      # also into the generated block of docs/fit.md

The recording is rated_step (10 deg crank step at 0.5 s) over 2 s at 1 ms, made here by
bench/make_fit_recording.make with four hidden plant values -- drive inertia plant.adjMotor.J, drive damping
plant.adjMotor.d, clamp friction plant.clamp.f and the motor's no-load speed plant.adjMotor.w_noLoad -- and
Gaussian noise of 1e-4 rad on the crank angle (seed 2026). The fit starts at the FMU's defaults (3e-6, 7.4e-5,
0.1, 48.69 rad/s), replays the recorded torque (--drive plant.tau_R) and matches plant.theta_R. Reported: wall
time of the whole command (loading included, FMUs already built), simulations, and each estimate's distance
from its hidden value in standard errors.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import make_fit_recording  # noqa: E402
from doc_block import load_note, write_block  # noqa: E402

from vsj_cosim.cli.app import main as cli  # noqa: E402

HIDDEN = {"adjMotor.J": 4.5e-6, "adjMotor.d": 1.0e-4, "clamp.f": 0.13, "adjMotor.w_noLoad": 45.0}
BOUNDS = {"adjMotor.J": "1e-7:1e-4:log", "adjMotor.d": "1e-6:1e-2:log", "clamp.f": "0.01:0.5:log",
          "adjMotor.w_noLoad": "20:100:log"}


def command(data: Path, out: Path, jobs: int) -> list[str]:
    args = ["fit", "rated_step", "--stop-time", "2.0", "--data", str(data), "--drive", "plant.tau_R",
            "--match", "plant.theta_R=theta_R", "--jobs", str(jobs), "--out", str(out), "--quiet"]
    for key, bounds in BOUNDS.items():
        args += ["--estimate", f"plant.{key}={bounds}"]
    return args


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write-doc", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        time_, columns = make_fit_recording.make(hidden=HIDDEN)
        data = folder / "recording.csv"
        make_fit_recording.write(data, time_, columns)
        with contextlib.redirect_stdout(io.StringIO()):  # a first run: FMUs extracted, libraries loaded
            cli(command(data, folder / "warm", 1))
        walls: dict[int, list[float]] = {2: [], 1: []}
        result = {}
        for _ in range(args.repeats):
            for jobs in (2, 1):
                out = folder / f"out{jobs}"
                started = time.perf_counter()
                with contextlib.redirect_stdout(io.StringIO()):
                    code = cli(command(data, out, jobs))
                walls[jobs].append(time.perf_counter() - started)
                if code != 0:
                    raise SystemExit(f"fit exited {code}")
                result = json.loads((out / "fit.json").read_text())
    lines = [f"4-parameter fit of a 2 s rated_step recording ({time_.size} samples, noise 1e-4 rad), "
             f"median of {args.repeats}:", ""]
    for jobs in (2, 1):
        lines.append(f"- `--jobs {jobs}`: {statistics.median(walls[jobs]):.2f} s wall "
                     f"(runs: {', '.join(f'{w:.2f}' for w in walls[jobs])} s)")
    lines.append(f"- {result['evaluations']} simulations ({result['jacobians']} Jacobians), optimizer: "
                 f"{result['optimizer']}")
    for key, true in HIDDEN.items():
        est = result["estimates"][f"plant.{key}"]
        lines.append(f"- plant.{key}: {est['value']:.6g} +- {est['stderr']:.2g} (hidden {true:g}: "
                     f"{(est['value'] - true) / est['stderr']:+.2f} standard errors; stderr "
                     f"{100 * est['stderr'] / true:.2g} % of the value)")
    lines.append(f"- warnings: {'; '.join(result['warnings']) or 'none'}")
    lines.append(f"- {load_note()}")
    text = "\n".join(lines)
    print(text)
    if args.write_doc:
        write_block("bench_fit", text, "python bench/bench_fit.py " + " ".join(sys.argv[1:]),
                    doc=ROOT / "docs" / "fit.md")


if __name__ == "__main__":
    main()
