#!/usr/bin/env python3
"""Makes the example recording of docs/fit.md: a crank-angle step of rated_step (10 deg at t = 0.5 s, 2 s)
on a joint whose drive inertia, drive damping and clamp friction are hidden, recorded as a test bench would
record it, with seeded sensor noise.

    python bench/make_fit_recording.py            # writes scenarios/data/rated_step_recording.csv

Hidden values (not the FMU's defaults, so that a fit has something to find): plant.adjMotor.J = 4.5e-6
kg.m2 (1.5 x the default), plant.adjMotor.d = 1.0e-4 N.m.s/rad, plant.clamp.f = 0.13.

Columns:
- plant.tau_R [N.m]: the adjustment motor torque the controller commanded, as applied from t_k to t_k+1
  (the master records an input at row k as the value of the step that ended at t_k: row k + 1 here);
  what a fit drives the plant with (`--drive plant.tau_R`), noiseless like a logged command;
- theta_R [rad]: the encoder's crank angle (plant.theta_R_meas, 2048 counts per motor revolution) plus
  Gaussian noise of 1e-4 rad (0.0057 deg; seed 2026): electrical noise and timing jitter of a bench
  recording, not modelled by the encoder model's quantization alone.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vsj_cosim.cli.commands.common import load  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402

HIDDEN = {"adjMotor.J": 4.5e-6, "adjMotor.d": 1.0e-4, "clamp.f": 0.13}
NOISE = 1e-4   # rad, the standard deviation of the Gaussian noise on theta_R
SEED = 2026
STOP = 2.0     # s


def make(hidden: dict[str, float] = HIDDEN, noise: float = NOISE, seed: int = SEED, stop: float = STOP,
         scenario: str = "rated_step") -> tuple[np.ndarray, dict[str, np.ndarray]]:
    sc = load(scenario, [f"experiment.stop_time={stop!r}"], quiet=True)
    sc = sc.with_system(instances={n: dataclasses.replace(s, parameters=dict(s.parameters))
                                   for n, s in sc.system.instances.items()}).with_experiment(record=["plant.tau_R", "plant.theta_R_meas"])
    sc.system.instances["plant"].parameters.update(hidden)
    res = run_scenario(sc, log=lambda _m: None)
    applied = np.append(res.values["plant.tau_R"][1:], res.values["plant.tau_R"][-1])
    rng = np.random.default_rng(seed)
    theta = res.values["plant.theta_R_meas"] + rng.normal(0.0, noise, res.time.size)
    return res.time, {"plant.tau_R [N.m]": applied, "theta_R [rad]": theta}


def write(path: Path, time: np.ndarray, columns: dict[str, np.ndarray]) -> None:
    lines = [",".join(["time [s]", *columns])]
    for k, t in enumerate(time):
        lines.append(",".join([f"{t:.6g}", *(repr(float(v[k])) for v in columns.values())]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "scenarios" / "data" / "rated_step_recording.csv")
    args = ap.parse_args()
    time, columns = make()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write(args.out, time, columns)
    print(f"wrote {args.out} ({time.size} rows; hidden {HIDDEN}, noise {NOISE:g} rad, seed {SEED})")


if __name__ == "__main__":
    main()
