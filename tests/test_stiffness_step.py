"""Issue 26: a stiffness step from 1500 N.m/rad is one `--set plant.K_start=1500` away. The start is checked against
the oracle's inversion of Eqs. 22/27 (plant_oracle.angle_for_stiffness), the hold before the step against the crank
encoder's resolution, the rise against the drive's speed limit: bounds computed here from the files' parameters."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import plant_oracle as o
from conftest import ROOT
from vsj_cosim.cli import main
from vsj_cosim.output.results import read_csv

SCEN = ROOT / "scenarios"
STEP = tomllib.loads((SCEN / "rated_stiffness_step.toml").read_text())
CTL = STEP["instances"]["controller"]["parameters"]
PLANT = {v["name"]: v.get("start") for v in
         tomllib.loads((ROOT / "fmu_src" / "VSJPlant" / "model.toml").read_text())["variable"]}
# one count of the crank-angle encoder, at the crank: it sits on the motor shaft, before the adjGear.ratio gearbox
COUNT = 2 * math.pi / (CTL["thetaSensor.counts"] * PLANT["adjGear.ratio"])


def dK_dtheta(K: float) -> float:
    theta, h = o.angle_for_stiffness(K), 1e-6
    return abs(o.stiffness(o.length(theta + h)) - o.stiffness(o.length(theta - h))) / (2 * h)


def hold_bound(K: float) -> float:
    """How far the loop may hold K off its reference at rest: the measured crank angle is the nearest count
    (+-1/2 count) and the PID's integrator rests where the quantized error stops changing (+-1 count): 1.5 counts
    of crank angle through the local slope dK/dtheta_R (which changes by < 0.1 % over those 2.4e-4 rad)."""
    return 1.5 * COUNT * dK_dtheta(K) * 1.001


def run(tmp_path: Path, *args: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict]:
    out = tmp_path / "o"
    assert main(["run", *args, "--no-plot", "--out", str(out), "-q"]) == 0
    t, v, _u = read_csv(out / "results.csv")
    return t, v, json.loads((out / "metrics.json").read_text())


def test_set_k_start_starts_any_scenario_there_within_the_encoder_resolution(tmp_path):
    """rated_sine starts at 2000 N.m/rad by its theta_R_start; K_start = 1500 (with a constant 1500 reference, its
    random disturbance off) wins over it: the crank starts at the oracle's angle and the loop holds K there within
    the encoder's resolution."""
    t, v, _m = run(tmp_path, "rated_sine", "--set", "plant.K_start=1500", "--set", "kref.offset=1500",
                   "--set", "kref.amplitude=0", "--set", "dist.variance=0", "--stop-time", "0.5")
    assert v["plant.theta_R"][0] == pytest.approx(o.angle_for_stiffness(1500.0), rel=1e-12)
    assert v["plant.K"][0] == pytest.approx(1500.0, rel=1e-12)
    assert np.max(np.abs(v["plant.K"] - 1500.0)) <= hold_bound(1500.0)


def test_the_shipped_stiffness_step(tmp_path):
    t, v, metrics = run(tmp_path, "rated_stiffness_step")
    step_time = STEP["instances"]["kref"]["parameters"]["stepTime"]
    before = t < step_time
    assert v["plant.K"][0] == pytest.approx(1500.0, rel=1e-12)
    assert np.max(np.abs(v["plant.K"][before] - 1500.0)) <= hold_bound(1500.0)
    values = next(m["values"] for m in metrics["metrics"] if m["kind"] == "step")
    # 10 % -> 90 % of the step (1600 -> 2400 N.m/rad) is a crank travel the motor cannot make faster than at its
    # no-load speed (adjMotor.w_noLoad at the motor shaft, / adjGear.ratio at the crank); less one sample of the
    # 1 ms communication grid on which the metric reads the crossings
    travel = o.angle_for_stiffness(1600.0) - o.angle_for_stiffness(2400.0)
    w_crank = PLANT["adjMotor.w_noLoad"] / PLANT["adjGear.ratio"]
    assert values["rise_time"] >= travel / w_crank - STEP["experiment"]["step"]
    # settled in the 2 % band before the run ends, at the oracle's end point
    assert values["settling_time"] < STEP["experiment"]["stop_time"] - step_time
    assert abs(v["plant.K"][-1] - 2500.0) <= 0.02 * 1000.0
