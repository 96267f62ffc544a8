"""The controller's configurations. The shipped gain sets (gain_sets.toml); the FMUs' defaults are the joint as
built, i.e. what scenarios/rated_sine.toml sets (checked on model.toml, and by running the FMUs with nothing but
the operating point set against the rated_* scenarios, bit for bit); every shipped scenario uses one gain set
exactly, with the drive, sensors and delay the set was tuned for."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from controller_config import GAIN_KEYS, IDEAL_SENSORS, gain_set, gain_sets, ideal_controller
from scenario_files import write_scenario
from vsj_cosim.master.run import run_scenario
from vsj_cosim.result import RunResult
from vsj_cosim.system.scenario import load_scenario

SCEN = ROOT / "scenarios"
FMU_OF = {"controller": "VSJStiffnessController", "plant": "VSJPlant"}
# shipped scenario (path under scenarios/, no suffix) -> the gain set its controller uses exactly
SCENARIO_GAINS = {"paper_sine": "ideal-fast", "paper_random": "ideal-fast", "paper_step": "paper",
                  "rated_sine": "rated", "rated_random": "rated", "rated_step": "rated",
                  "rated_stiffness_step": "rated",
                  "robustness/mismatch_sine": "ideal-fast", "robustness/moving_sine": "rated",
                  "rated_sine_uncertain": "rated", "rated_random_uncertain": "rated"}
# written by vsj-cosim tune (docs/controller.md 7.5): gains of their own, not a shipped set, on the joint before
# issue 21 (rated drive), kept for comparison
TUNED = {"rated_sine_best_nominal", "rated_random_best_nominal"}
# the robust configuration of issue 23 (docs/controller.md 7.6), written by bench/robust_best.py on the joint as
# built (the electrical drive of rated_*)
ROBUST = {"rated_sine_best", "rated_random_best", "rated_sine_best_uncertain", "rated_random_best_uncertain"}
NO_CONTROLLER = {"paper_open_loop"}
# What a scenario sets beyond the joint: its operating point -- the load case (the inputs tau_M, tau_L), where
# the crank starts (theta_R_start or K_start), and what the controller follows (rated_step: a crank angle
# command). These stay at the FMUs' neutral defaults (an unloaded joint at rest at 135 deg, stiffness control).
OPERATING_POINT = {"plant": ("tau_M", "tau_L", "theta_R_start", "K_start"), "controller": ("mode",)}


def variables(fmu: str) -> dict[str, dict]:
    data = tomllib.loads((ROOT / "fmu_src" / fmu / "model.toml").read_text(encoding="utf-8"))
    return {v["name"]: v for v in data["variable"]}


def scenario(name: str) -> dict:
    return tomllib.loads((SCEN / f"{name}.toml").read_text(encoding="utf-8"))


def effective(name: str, inst: str) -> dict:
    """The start values an instance of a shipped scenario runs with: its FMU's defaults, then the file's."""
    starts = {k: v["start"] for k, v in variables(FMU_OF[inst]).items() if "start" in v}
    return {**starts, **scenario(name)["instances"][inst].get("parameters", {})}


def test_every_shipped_scenario_is_classified() -> None:
    shipped = {str(p.relative_to(SCEN).with_suffix("")) for p in SCEN.rglob("*.toml")}
    assert shipped == set(SCENARIO_GAINS) | TUNED | ROBUST | NO_CONTROLLER
    assert all(FMU_OF["controller"] not in (SCEN / f"{n}.toml").read_text() for n in NO_CONTROLLER)


def test_the_three_gain_sets_and_their_drives() -> None:
    sets = gain_sets()
    assert set(sets) == {"ideal-fast", "paper", "rated"}
    assert {k: s["drive"] for k, s in sets.items()} == {"ideal-fast": "ideal", "paper": "ideal", "rated": "rated"}


def test_model_defaults_are_the_rated_joint_of_rated_sine() -> None:
    """model.toml's start values are what rated_sine.toml sets on the controller and the plant: the `rated`
    gain set with its slew limit, the encoders and their mounting, the one sample of delay, the rated drive and
    the crank angle measured at the motor. Not compared: the operating point and the input start values (the
    connections overwrite these before the first sample)."""
    controller = variables("VSJStiffnessController")
    assert {k: float(controller[k]["start"]) for k in GAIN_KEYS} == gain_set("rated")
    for inst, fmu in FMU_OF.items():
        var = variables(fmu)
        params = scenario("rated_sine")["instances"][inst]["parameters"]
        joint = {k: v for k, v in params.items()
                 if var[k]["causality"] == "parameter" and k not in OPERATING_POINT[inst]}
        assert joint == {k: var[k]["start"] for k in joint}, inst
    ctl = scenario("rated_sine")["instances"]["controller"]["parameters"]
    assert {*GAIN_KEYS, *IDEAL_SENSORS, "thetaSensor.mount"} <= ctl.keys()  # all of it was compared


@pytest.mark.parametrize("name", sorted(SCENARIO_GAINS))
def test_scenarios_use_a_shipped_gain_set_exactly(name: str) -> None:
    """With the drive and sensors the set was tuned for: an `ideal` set with the ideal drive, ideal sensors
    and no delay (which the file must set, the defaults being the rated joint's), the `rated` set with the
    rated drive and rated_sine's encoders and delay."""
    ctl, plant = effective(name, "controller"), effective(name, "plant")
    set_name = SCENARIO_GAINS[name]
    assert {k: ctl[k] for k in GAIN_KEYS} == gain_set(set_name)
    drive = gain_sets()[set_name]["drive"]
    # the `rated` set was tuned on the rated drive; the joint as built runs it on the electrical drive,
    # whose steady envelope is the rated one (not re-tuned: the scenario notes say so)
    assert plant["adjMotor.drive"] == drive or (drive == "rated" and plant["adjMotor.drive"] == "electrical")
    rated = effective("rated_sine", "controller")
    sensors = IDEAL_SENSORS if drive == "ideal" else {k: rated[k] for k in IDEAL_SENSORS}
    assert {k: ctl[k] for k in IDEAL_SENSORS} == sensors
    assert drive == "ideal" or (min(sensors.values()) > 0 and ctl["thetaSensor.mount"] == rated["thetaSensor.mount"])


@pytest.mark.parametrize("name", sorted(TUNED))
def test_tuned_scenarios_state_their_whole_controller(name: str) -> None:
    """Their gains are the tuner's and their joint the rated one, each stated in the file (no default taken)."""
    ctl = scenario(name)["instances"]["controller"]["parameters"]
    assert {*GAIN_KEYS, *IDEAL_SENSORS, "thetaSensor.mount"} <= ctl.keys()
    assert scenario(name)["instances"]["plant"]["parameters"]["adjMotor.drive"] == "rated"


@pytest.mark.parametrize("name", sorted(ROBUST))
def test_robust_scenarios_state_their_whole_controller_on_the_joint_as_built(name: str) -> None:
    """The robust files state every gain and sensor of their controller, on the drive of rated_* (no default taken)."""
    ctl = scenario(name)["instances"]["controller"]["parameters"]
    assert {*GAIN_KEYS, *IDEAL_SENSORS, "thetaSensor.mount"} <= ctl.keys()
    assert (scenario(name)["instances"]["plant"]["parameters"]["adjMotor.drive"]
            == scenario("rated_sine")["instances"]["plant"]["parameters"]["adjMotor.drive"] == "electrical")


# ---------------------------------------------------------------- the FMUs with their defaults, run

def run(path: Path, overrides: tuple[str, ...] = ()) -> RunResult:
    result = run_scenario(load_scenario(path, list(overrides)), log=lambda _m: None)
    assert result.complete
    return result


def assert_same_record(a: RunResult, b: RunResult) -> None:
    assert a.time.tobytes() == b.time.tobytes()
    assert a.values.keys() == b.values.keys()
    for key in a.values:
        assert a.values[key].dtype == b.values[key].dtype, key
        assert a.values[key].tobytes() == b.values[key].tobytes(), key


def with_defaults(name: str, path: Path, keep: dict[str, tuple[str, ...]]) -> Path:
    """The scenario `name` with its signals, wiring and record, but on the plant and the controller only the
    parameters in `keep` (the rest left at the FMUs' defaults)."""
    sc = scenario(name)
    instances = {}
    for inst, spec in sc["instances"].items():
        params = spec.get("parameters", {})
        if inst in FMU_OF:
            params = {k: v for k, v in params.items() if k in keep.get(inst, ())}
        instances[inst] = (spec["fmu"], params)
    return write_scenario(path, experiment=sc["experiment"], instances=instances, record=sc["record"],
                          connections=[(c["from"], c["to"]) for c in sc["connections"]], name=f"{name}_defaults")


@pytest.mark.parametrize("name", ["rated_sine", "rated_random", "rated_step"])
def test_the_defaults_at_the_operating_point_are_the_rated_scenario(name: str, tmp_path: Path) -> None:
    """Plant and controller with nothing set but the operating point record what the rated_* file records,
    bit for bit: everything else the file sets on them is the FMUs' default."""
    defaults = run(with_defaults(name, tmp_path / "defaults.toml", dict(OPERATING_POINT)))
    assert_same_record(defaults, run(SCEN / f"{name}.toml"))
    assert np.ptp(defaults.values["plant.theta_R"]) > 0.05  # the crank moved: not a comparison of idle runs


def test_no_parameter_at_all_is_rated_sine_at_the_fmus_operating_point(tmp_path: Path) -> None:
    """No parameter on the plant or the controller: rated_sine with its operating point moved to the FMUs'
    defaults (no joint motor torque, no load, the crank starting at 135 deg), bit for bit. The controller's
    input start value theta_R (rated_sine: 132.7 deg) is not moved: the master passes the connected outputs
    to the inputs during initialization (a tool that does not, fmpy.ssp, starts from the start value)."""
    plant = variables("VSJPlant")
    bare = run(with_defaults("rated_sine", tmp_path / "bare.toml", {}))
    moved = run(SCEN / "rated_sine.toml", tuple(f"plant.{k}={plant[k]['start']!r}" for k in OPERATING_POINT["plant"]))
    assert_same_record(bare, moved)
    assert np.ptp(bare.values["plant.K"]) > 1000.0  # the stiffness followed the sine


def test_the_idealised_controller_turns_rated_sine_into_paper_sine() -> None:
    """docs/controller.md 5.0: the ideal drive without the slider's spring reaction (Eq. 30), Eq. 29's lever, and
    ideal_controller() (ideal-fast, ideal sensors, no delay, no slew limit) as --set overrides make rated_sine
    paper_sine, bit for bit on every signal both record (the
    files differ otherwise only in the wiring plant.theta_R_meas / plant.theta_R, equal without backlash)."""
    overrides = ("plant.adjMotor.drive=ideal", "plant.clamp.springReaction=false", "plant.clamp.lever=eccentricity",
                 *(f"controller.{k}={v!r}" for k, v in ideal_controller().items()))
    ideal, paper = run(SCEN / "rated_sine.toml", overrides), run(SCEN / "paper_sine.toml")
    shared = ideal.values.keys() & paper.values.keys()
    assert {"plant.K", "controller.tau_R", "plant.theta_R"} <= shared
    assert ideal.time.tobytes() == paper.time.tobytes()
    for key in shared:
        assert ideal.values[key].tobytes() == paper.values[key].tobytes(), key
