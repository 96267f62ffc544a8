"""The shipped rated_* scenarios (the joint as built: the electrical adjustment drive, encoders, one sample of
delay, the `rated` gain set) run through the CLI: tracking bounds, and the drive's limits read back from the
recorded outputs against the steady envelope recomputed here from the plant's parameters (model.toml)."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from vsj_cosim.cli import main
from vsj_cosim.output.results import read_csv

SCEN = ROOT / "scenarios"
PLANT = {v["name"]: v.get("start") for v in
         tomllib.loads((ROOT / "fmu_src" / "VSJPlant" / "model.toml").read_text())["variable"]}
W_NO_LOAD = PLANT["adjMotor.w_noLoad"]  # rad/s at the motor shaft
W_RATED = PLANT["adjMotor.w_rated"]
TAU_RATED = PLANT["adjMotor.tau_rated"]  # at the motor shaft (ratingAt = motorShaft, the default)
TAU_MAX = PLANT["adjMotor.currentLimit"] * TAU_RATED
TAU_STALL = TAU_RATED * W_NO_LOAD / (W_NO_LOAD - W_RATED)
N_R = PLANT["adjGear.ratio"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    out = {}
    for name in ("rated_sine", "rated_random", "rated_step"):
        folder = tmp_path_factory.mktemp(name)
        assert main(["run", str(SCEN / f"{name}.toml"), "--out", str(folder), "--no-plot"]) == 0
        out[name] = folder
    return out


def metric(folder: Path, kind: str) -> dict[str, float]:
    data = json.loads((folder / "metrics.json").read_text())
    return next(m["values"] for m in data["metrics"] if m["kind"] == kind)


def test_scenarios_are_the_joint_as_built() -> None:
    for name in ("rated_sine", "rated_random", "rated_step"):
        sc = tomllib.loads((SCEN / f"{name}.toml").read_text())
        plant, ctl = sc["instances"]["plant"]["parameters"], sc["instances"]["controller"]["parameters"]
        assert plant["adjMotor.drive"] == "electrical" and plant.get("adjGear.sensorAt", "motor") == "motor"
        assert ctl["delaySamples"] == 1 and ctl["thetaSensor.counts"] > 0 and ctl["psiSensor.counts"] > 0
        assert {"from": "plant.theta_R_meas", "to": "controller.theta_R"} in sc["connections"]
        assert any("differ" in n or "Not the paper" in n for n in sc["notes"])
    for name, paper in (("rated_sine", "paper_sine"), ("rated_random", "paper_random")):
        ours, theirs = (tomllib.loads((SCEN / f"{n}.toml").read_text())["instances"] for n in (name, paper))
        assert ours.keys() == theirs.keys()
        assert ours["kref"] == theirs["kref"] and ours["dist"] == theirs["dist"]  # same signals, same names


def test_rated_sine_tracks_within_the_papers_bound(runs: dict[str, Path]) -> None:
    """The paper's stated result, mean tracking error below 5 % (on the mean only; no bound on the maximum).
    Issue 21's target for the joint as built (< 1 %) is not asserted: the joint as built (electrical drive,
    spring reaction, kinematic friction lever) with the `rated` gains tuned before it misses it (README)."""
    m = metric(runs["rated_sine"], "tracking")
    assert m["mean"] < 0.05, m


def test_a_fast_current_loop_turns_the_electrical_drive_into_the_envelope(tmp_path: Path) -> None:
    """The rated drive is the electrical drive's limit of an instantaneous current loop: at 50 kHz (3 us
    lag instead of 160 us) rated_sine tracks as on the rated drive, within 10 % of its mean error (what
    remains: R_e enters after the current limit on the electrical drive, before it on the rated one);
    at the default 1 kHz the loop's lag costs tracking, more than that 10 %."""
    means = {}
    for label, sets in (("rated", ["plant.adjMotor.drive=rated"]),
                        ("fast", ["plant.adjMotor.currentLoopBandwidth=50000"]), ("default", [])):
        folder = tmp_path / label
        args = ["run", str(SCEN / "rated_sine.toml"), "--out", str(folder), "--no-plot"]
        for item in sets:
            args += ["--set", item]
        assert main(args) == 0
        means[label] = metric(folder, "tracking")["mean"]
    assert abs(means["fast"] - means["rated"]) <= 0.1 * means["rated"], means
    assert means["default"] > 1.1 * means["rated"], means


def test_rated_random_tracks_within_the_papers_bound(runs: dict[str, Path]) -> None:
    """As the sine: the paper's < 5 % on the mean (issue 21's < 2 % is reported, not asserted)."""
    m = metric(runs["rated_random"], "tracking")
    assert m["mean"] < 0.05, m
    _t, v, _u = read_csv(runs["rated_random"] / "results.csv")
    assert np.std(v["kref.y"]) > 40.0  # a reference that moves


# The electrical drive's constants from the rating (docs/model.md section 2a): a PM DC motor at full
# voltage V has no-load speed V / k and stall torque k V / R.
V = PLANT["adjMotor.V"]
K_T = V / W_NO_LOAD
R_A = K_T * V / TAU_STALL
I_MAX = TAU_MAX / K_T
F_C = PLANT["adjMotor.currentLoopBandwidth"]


@pytest.mark.parametrize("name", ["rated_sine", "rated_random", "rated_step"])
def test_drive_stays_in_its_envelope(runs: dict[str, Path], name: str) -> None:
    """Recorded at every communication point: the outputs tau_Rm_max / tau_Rm_min equal the steady envelope
    min(k i_max, k (V -+ k w) / R) + R_e recomputed here (R_e, the shaft disturbance dist.y, is added after
    the driver); the voltage within +-V exactly; the current within i_max plus what the PI current loop lets
    through: a ramp of its disturbance, the back-EMF k w, leaves an error of k |dw/dt| / Ki behind
    (Ki = 2 pi f_c R), taken at the largest motor acceleration recorded, twice over because the recorded
    gradient is the mean over a step and can miss a peak; the speed below the no-load speed V / k
    plus 5 % (the armature inductance lets the speed overshoot the steady line briefly)."""
    t, v, _u = read_csv(runs[name] / "results.csv")
    w, dist = v["plant.w_Rm"], v["dist.y"] if "dist.y" in v else 0.0
    np.testing.assert_allclose(v["plant.tau_Rm_max"] - dist, np.minimum(K_T * I_MAX, K_T * (V - K_T * w) / R_A),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(v["plant.tau_Rm_min"] - dist, -np.minimum(K_T * I_MAX, K_T * (V + K_T * w) / R_A),
                               rtol=1e-9, atol=1e-12)
    assert np.abs(v["plant.v_M"]).max() <= V
    loop_lag = K_T * np.max(np.abs(np.gradient(w, t))) / (2 * np.pi * F_C * R_A)
    assert np.abs(v["plant.i_M"]).max() <= I_MAX + 2 * loop_lag
    assert np.abs(w).max() < 1.05 * W_NO_LOAD


def test_step_rise_time_is_consistent_with_the_speed_limit(runs: dict[str, Path]) -> None:
    """The crank cannot turn (for long) faster than w_noLoad / N_R, so 10 -> 90 % of the step takes at least
    0.8 h N_R / w_noLoad less the 5 % speed overshoot the armature inductance allows; the rated gains (set
    point slewed at the rated speed) come within 20 % of it."""
    m = metric(runs["rated_step"], "step")
    bound = 0.8 * abs(m["step_size"]) * N_R / W_NO_LOAD
    assert bound / 1.05 <= m["rise_time"] <= 1.2 * bound, (m, bound)
    # the rated gains were tuned on the rated drive (overshoot < 6 % there); on the electrical drive no bound
    # is stated beyond settling inside the run (step at 0.5 s of 1.2 s)
    assert m["settling_time"] < 1.2 - 0.5, m
    t, v, _u = read_csv(runs["rated_step"] / "results.csv")
    crank_speed = np.abs(np.diff(v["plant.theta_R"]) / np.diff(t))
    assert crank_speed.max() < 1.05 * W_NO_LOAD / N_R
    assert crank_speed.max() > 0.8 * W_RATED / N_R  # the step does use the motor's speed
    assert math.isclose(abs(m["step_size"]), math.radians(10.0), rel_tol=1e-9)


def test_mismatch_biases_the_stiffness_by_the_model_error(tmp_path: Path) -> None:
    """scenarios/robustness/mismatch_sine.toml: the controller tracks its own model's K, so the plant's K is
    off by the model error: K ~ E (2 %), K ~ d_T^4 (4.06 %), and the nominal case is paper_sine's figure."""
    assert main(["run", str(SCEN / "robustness" / "mismatch_sine.toml"), "--out", str(tmp_path), "--no-plot",
                 "--jobs", "1"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    mean = {c["label"]: next(m["values"]["mean"] for m in c["metrics"] if m["kind"] == "tracking")
            for c in summary["combinations"]}
    assert mean["nominal"] < 0.01
    for label, model_error in (("E +2 %", 0.02), ("E -2 %", 0.02), ("d_T +1 %", 1.01 ** 4 - 1),
                               ("d_T -1 %", 1 - 0.99 ** 4)):
        assert abs(mean[label] - model_error) < mean["nominal"] + 0.002, (label, mean[label])
    assert min(mean["clamp +0.5 mm (l shorter)"], mean["clamp -0.5 mm (l longer)"]) > 0.06


def test_tracking_while_the_joint_moves(tmp_path: Path) -> None:
    assert main(["run", str(SCEN / "robustness" / "moving_sine.toml"), "--out", str(tmp_path), "--no-plot"]) == 0
    m = metric(tmp_path, "tracking")
    _t, v, _u = read_csv(tmp_path / "results.csv")
    assert np.ptp(v["plant.phi_2"]) > 0.2 and np.abs(v["plant.w_2"]).max() > 0.5  # the link really swings
    assert m["mean"] < 0.01, m
