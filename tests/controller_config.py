"""The controller configurations the tests name. VSJStiffnessController's defaults are the joint as built
(the `rated` gain set with its slew limit, encoders, one sample of computation delay); a test of the paper's
idealised controller, or of the equations with exact inputs, sets that configuration explicitly, read from
the one source of the gains, gain_sets.toml."""
from __future__ import annotations

import tomllib
from pathlib import Path

GAIN_SETS = Path(__file__).resolve().parents[1] / "fmu_src" / "VSJStiffnessController" / "gain_sets.toml"
# what a gain set fixes: the PID and the set point's slew limit (0, unlimited, where a set has none)
GAIN_KEYS = ("pid.Kp", "pid.Ki", "pid.Kd", "pid.Tf", "slewRate")
# the paper's idealised sensors and timing: exact psi and theta_R, the torque applied at its own sample
IDEAL_SENSORS: dict[str, int] = {"thetaSensor.counts": 0, "psiSensor.counts": 0, "delaySamples": 0}


def gain_sets() -> dict[str, dict]:
    return tomllib.loads(GAIN_SETS.read_text(encoding="utf-8"))


def gain_set(name: str) -> dict[str, float]:
    """The parameters of a shipped gain set (a missing slewRate is 0: no limit)."""
    s = gain_sets()[name]
    return {k: float(s.get(k, 0.0)) for k in GAIN_KEYS}


def ideal_controller(gains: str = "ideal-fast") -> dict[str, float | int]:
    """The paper's idealised controller, as the paper_*.toml files set it."""
    return {**gain_set(gains), **IDEAL_SENSORS}


def on_top(base: dict, params: dict) -> dict:
    """`params` over `base`, both by variable name ("a__b" in a keyword stands for "a.b", as fmu_helpers.Slave
    reads it), so that a test's own value replaces the base's instead of being set after it."""
    return {**base, **{k.replace("__", "."): v for k, v in params.items()}}
