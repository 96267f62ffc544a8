"""The cases of the robustness study (bench/robustness.py): what each factor changes, as `--set` overrides
of the shipped rated_* scenarios. One source for each value: the realistic sensors and delay are read from
scenarios/rated_sine.toml, the mismatch cases from scenarios/robustness/mismatch_sine.toml, the gains from
gain_sets.toml."""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
BASES = {"sine": SCENARIOS / "rated_sine.toml", "random": SCENARIOS / "rated_random.toml",
         "step": SCENARIOS / "rated_step.toml"}
MOVING = SCENARIOS / "robustness" / "moving_sine.toml"
GAIN_SETS = ROOT / "fmu_src" / "VSJStiffnessController" / "gain_sets.toml"
STUDIED_SETS = ("paper", "rated")
CONTROLLER_KEYS = ("pid.Kp", "pid.Ki", "pid.Kd", "pid.Tf", "slewRate")
SENSOR_KEYS = ("thetaSensor.counts", "thetaSensor.mount", "psiSensor.counts")
R_E_VARIANCE = 2.5e-5  # (0.005 N.m)^2, the scenarios' R_e
DEG = math.pi / 180.0


@dataclass(frozen=True)
class Case:
    label: str
    overrides: tuple[str, ...]  # on top of NOMINAL
    group: str


def _toml(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def gain_overrides(name: str) -> list[str]:
    s = _toml(GAIN_SETS)[name]
    return [f"controller.{k}={float(s.get(k, 0.0))!r}" for k in CONTROLLER_KEYS]


def _rated_controller() -> dict:
    return _toml(BASES["sine"])["instances"]["controller"]["parameters"]


# The paper's idealised joint on the rated_* files: ideal drive, ideal sensors, no delay (the files' wiring
# reads plant.theta_R_meas, which equals theta_R without backlash).
NOMINAL = ("plant.adjMotor.drive=1", "controller.thetaSensor.counts=0", "controller.psiSensor.counts=0",
           "controller.delaySamples=0")


def sensors() -> tuple[str, ...]:
    c = _rated_controller()
    return tuple(f"controller.{k}={c[k]}" for k in SENSOR_KEYS)


def delay() -> str:
    return f"controller.delaySamples={_rated_controller()['delaySamples']}"


def mismatch_cases() -> list[Case]:
    sweep = _toml(SCENARIOS / "robustness" / "mismatch_sine.toml")["sweep"]
    cases = []
    for i, label in enumerate(sweep["labels"]):
        if label == "nominal":
            continue
        sets = tuple(f"{k}={v[i]!r}" for k, v in sweep["parameters"].items())
        cases.append(Case(f"mismatch: {label}", sets, "mismatch"))
    return cases


RATED_DRIVE = "plant.adjMotor.drive=2"
REALISTIC_LABEL = ("all realistic together: rated drive (motor-shaft rating), backlash 1 deg, load 10 N.m, "
                   "encoders, 1 sample delay, E +2 %")


def cases() -> list[Case]:
    out = [Case("nominal (the paper's idealised joint)", (), "nominal"),
           Case("rated drive, 0.2 N.m at the motor shaft", (RATED_DRIVE,), "drive"),
           Case("rated drive, 0.2 N.m at the gearbox output", (RATED_DRIVE, "plant.adjMotor.ratingAt=2"), "drive")]
    out += [Case(f"backlash {b:g} deg (angle measured at the motor)", (f"plant.adjGear.backlash={b * DEG!r}",),
                 "backlash") for b in (0.5, 1.0, 2.0)]
    out += [Case(f"joint load {t:g} N.m", (f"plant.tau_L={t:g}",), "load") for t in (5.0, 10.0, 20.0, 25.0)]
    out += [Case(f"delay {d} sample{'s' if d > 1 else ''}", (f"controller.delaySamples={d}",), "delay")
            for d in (1, 2)]
    out.append(Case("encoders (as rated_*: 2048 counts per motor rev., 16384 for psi)", sensors(), "sensors"))
    out += mismatch_cases()
    out.append(Case("R_e 2x (std 0.01 N.m)", (f"dist.variance={4 * R_E_VARIANCE!r}",), "disturbance"))
    e_plus = next(c for c in mismatch_cases() if c.label.endswith("E +2 %"))
    out.append(Case(REALISTIC_LABEL, (RATED_DRIVE, f"plant.adjGear.backlash={DEG!r}", "plant.tau_L=10",
                                      *sensors(), delay(), *e_plus.overrides), "all"))
    return out
