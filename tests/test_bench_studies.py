"""The helpers of the studies in bench/ (robustness.py, fig22.py) that decide what they report: the cases name
real FMU variables, the correlations and the verdicts come out right on closed-form signals, the scenario notes
are rewritten in place. The studies themselves run minutes of simulations and are not run here."""
from __future__ import annotations

import math
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
import fig22  # noqa: E402
import robustness_cases as rc  # noqa: E402
from doc_block import verdict  # noqa: E402

FMUS = {"plant": "VSJPlant", "controller": "VSJStiffnessController", "dist": "VSJSignal", "motor": "VSJSignal"}
DERIVED = {"k": 0.25, "R": 2.2, "i_max": 0.8, "w_rated": 41.4}  # any values: only the names are checked here


def variable_names(fmu: str) -> set[str]:
    table = tomllib.loads((ROOT / "fmu_src" / fmu / "model.toml").read_text(encoding="utf-8"))
    return {v["name"] for v in table["variable"]}


def test_every_override_names_a_variable_of_its_instance():
    overrides = [o for c in rc.cases(DERIVED) for o in (c.drive, *c.overrides)]
    overrides += [rc.IDEAL, *rc.moving_overrides(10.0)]
    for o in overrides:
        name, _value = o.split("=", 1)
        instance, variable = name.split(".", 1)
        assert variable in variable_names(FMUS[instance]), o


def test_supply_case_states_k_and_r_and_lowers_only_v():
    sets = dict(o.split("=", 1) for o in rc.supply_overrides(DERIVED))
    assert float(sets["plant.adjMotor.V"]) == pytest.approx(0.9 * rc.plant_default("adjMotor.V"), rel=1e-15)
    assert float(sets["plant.adjMotor.k"]) == DERIVED["k"] and float(sets["plant.adjMotor.R"]) == DERIVED["R"]


def test_moving_load_is_held_by_the_joint_motor_through_the_reducer():
    # the file's own 0.05 N.m holding torque at its 2 N.m load: 2 / (50 * 0.8)
    sets = dict(o.split("=", 1) for o in rc.moving_overrides(2.0))
    assert float(sets["motor.offset"]) == pytest.approx(0.05, rel=1e-12)


def test_verdicts_follow_the_figures():
    assert verdict(0.0099, rc.TARGET_SINE_MEAN) == "met" and verdict(0.0101, rc.TARGET_SINE_MEAN) == "missed"
    assert fig22.verdict(-0.6) == "reproduced" and fig22.verdict(-0.4) == "not reproduced"


def test_correlations_of_a_torque_in_quadrature_with_the_stiffness():
    # over two whole periods -cos is uncorrelated with sin and perfectly anti-correlated with its derivative:
    # the samples 0 and 2 s coincide in phase with sin = 0 (no bias), and np.gradient's one-sided ends are
    # (2 pi h)^2 / 6 = 7e-6 low at 2 of 2001 samples, which moves a correlation of -1 only at second order
    # (~1e-14); the bounds leave a wide margin over that and rounding, and lie far below any correlation reported
    t = np.arange(0.0, 2.0 + 1e-12, 1e-3)
    k_e = 2000.0 + 1000.0 * np.sin(2 * math.pi * t)
    tau = -0.1 * np.cos(2 * math.pi * t)
    assert abs(fig22.corr(tau, k_e)) < 1e-9
    assert fig22.corr(tau, np.gradient(k_e, t)) == pytest.approx(-1.0, abs=1e-9)


def test_write_note_replaces_the_fig22_note_and_keeps_the_others(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nnotes = [\n  "first.",\n  "Fig. 22 old.",\n]\n\n[experiment]\n', encoding="utf-8")
    fig22.write_note(path, '  "Fig. 22 new.",')
    fig22.write_note(path, '  "Fig. 22 newer.",')
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    assert data["notes"] == ["first.", "Fig. 22 newer."] and "experiment" in data
