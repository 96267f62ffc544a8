"""The cases of the robustness study (bench/robustness.py): what each factor changes, as `--set` overrides
of the shipped rated_* scenarios, which are the joint as built (issue 21): the electrical adjustment drive with
the rating read at the motor shaft, the spring reaction, the kinematic friction lever, encoders, one sample of
delay and the `rated` gains. One source for each value: the defaults are read from the FMUs' model.toml, the
mismatch cases from scenarios/robustness/mismatch_sine.toml, the drive's derived constants from the built FMU."""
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
PLANT_TOML = ROOT / "fmu_src" / "VSJPlant" / "model.toml"
R_E_VARIANCE = 2.5e-5  # (0.005 N.m)^2, the scenarios' R_e
DEG = math.pi / 180.0

# Every job states its drive (moving_sine.toml still names the torque-envelope drive): the base and the drive
# the ideal-drive value beside each row runs on (AdjDrive items of VSJPlant's model.toml).
ELECTRICAL = "plant.adjMotor.drive=3"
IDEAL = "plant.adjMotor.drive=1"
ENVELOPE = "plant.adjMotor.drive=2"
# mode stiffnessEst reads the joint torque; the est variants of the base files add this connection
EST_MODE = "controller.mode=4"
EST_CONNECTION = '\n[[connections]]\nfrom = "plant.tau_J_meas"\nto = "controller.tau_J"\n'
# targets of issue 21 ("Done when") for the joint as built: a row's verdict is computed from its figures
TARGET_SINE_MEAN = 0.01
TARGET_RANDOM_MEAN = 0.02
TARGET_SPEED_FACTOR = 1.3  # max |w_Rm| over the rated motor-shaft speed
TAU_SENSOR_ERROR = 0.05  # N.m: the offset and the rms noise of issue 21 item 4 (the controller's est.sigma default)
LOADS_MOVING = (0.0, 2.0, 5.0, 10.0, 20.0)  # N.m, the moving-joint table


@dataclass(frozen=True)
class Case:
    label: str
    overrides: tuple[str, ...]  # on top of the base files and the drive
    group: str
    drive: str = ELECTRICAL
    ideal: bool = True  # also run on the ideal drive (False: the factor does not exist there)
    est: bool = False  # mode stiffnessEst on the base files with tau_J_meas wired (sine and random only)
    speed_scale: float = 1.0  # the rated motor-shaft speed is adjMotor.w_rated times this (gearbox reading: N_R)

    @property
    def bases(self) -> tuple[str, ...]:
        return ("sine", "random") if self.est else ("sine", "random", "step")


def _toml(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def plant_default(name: str) -> float:
    """A VSJPlant parameter's start value from model.toml (the FMU's default)."""
    for v in _toml(PLANT_TOML)["variable"]:
        if v["name"] == name:
            return float(v["start"])
    raise KeyError(f"{PLANT_TOML}: no variable {name!r}")


def mismatch_cases() -> list[Case]:
    sweep = _toml(SCENARIOS / "robustness" / "mismatch_sine.toml")["sweep"]
    cases = []
    for i, label in enumerate(sweep["labels"]):
        if label == "nominal":
            continue
        sets = tuple(f"{k}={v[i]!r}" for k, v in sweep["parameters"].items())
        cases.append(Case(f"mismatch: {label}", sets, "mismatch"))
    return cases


def supply_overrides(derived: dict[str, float], factor: float = 0.9) -> tuple[str, ...]:
    """adjMotor.V times `factor` with k and R stated at their values derived at the nominal supply: with k = R = 0
    the FMU derives them from V (k = V / no-load speed), so a lower V would describe another motor with the same
    rating instead of the same motor on a weaker supply."""
    return (f"plant.adjMotor.V={factor * plant_default('adjMotor.V')!r}", f"plant.adjMotor.k={derived['k']!r}",
            f"plant.adjMotor.R={derived['R']!r}")


def cases(derived: dict[str, float]) -> list[Case]:
    """derived: the electrical drive's k (N.m/A) and R (Ohm) in use at the defaults (adjMotor.k_eff, R_eff)."""
    j_r = plant_default("adjMotor.J")
    n_r = plant_default("adjGear.ratio")
    out = [Case("the joint as built (rated_* as shipped)", (), "nominal"),
           Case("rating read at the gearbox output", ("plant.adjMotor.ratingAt=2",), "drive", ideal=False,
                speed_scale=n_r),
           Case("torque-envelope drive (adjMotor.drive = rated), motor-shaft rating", (), "drive", drive=ENVELOPE,
                ideal=False),
           Case("no spring reaction (the paper's Eq. 30)", ("plant.clamp.springReaction=false",), "spring")]
    out += [Case(f"J_R x{f:g} ({f * j_r:.2g} kg.m2)", (f"plant.adjMotor.J={f * j_r!r}",), "inertia")
            for f in (0.5, 2.0, 3.0)]
    out += [Case(f"backlash {b:g} deg (angle measured at the motor)", (f"plant.adjGear.backlash={b * DEG!r}",),
                 "backlash") for b in (0.25, 0.5, 1.0, 2.0)]
    out += [Case("no delay (0 samples)", ("controller.delaySamples=0",), "delay"),
            Case("delay 2 samples", ("controller.delaySamples=2",), "delay"),
            Case("ideal angle sensors (no encoders)", ("controller.thetaSensor.counts=0",
                                                       "controller.psiSensor.counts=0"), "sensors")]
    est = "stiffnessEst (reads tau_J_meas)"
    out += [Case(f"{est}, perfect torque sensor", (EST_MODE,), "torque sensor", est=True),
            Case(f"{est}, sensor offset +{TAU_SENSOR_ERROR:g} N.m", (EST_MODE, f"plant.tauSensor.offset={TAU_SENSOR_ERROR!r}"),
                 "torque sensor", est=True),
            Case(f"{est}, sensor offset -{TAU_SENSOR_ERROR:g} N.m", (EST_MODE, f"plant.tauSensor.offset={-TAU_SENSOR_ERROR!r}"),
                 "torque sensor", est=True),
            Case(f"{est}, sensor noise {TAU_SENSOR_ERROR:g} N.m rms", (EST_MODE, f"plant.tauSensor.noise={TAU_SENSOR_ERROR!r}"),
                 "torque sensor", est=True)]
    out += [Case(f"clamp breakaway f_s / f = {r:g} (clamp.staticRatio)", (f"plant.clamp.staticRatio={r!r}",), "friction")
            for r in (1.2, 1.5)]
    out.append(Case("friction lever L_3 (clamp.lever = eccentricity, Eq. 29)", ("plant.clamp.lever=1",), "friction"))
    out += mismatch_cases()
    out.append(Case("supply -10 % (k, R of the 12 V motor stated)", supply_overrides(derived), "supply", ideal=False))
    out.append(Case("R_e 2x (std 0.01 N.m)", (f"dist.variance={4 * R_E_VARIANCE!r}",), "disturbance"))
    e_plus = next(c for c in mismatch_cases() if c.label.endswith("E +2 %"))
    out.append(Case(REALISTIC_LABEL, (f"plant.adjGear.backlash={DEG!r}", "plant.tau_L=10", "plant.clamp.staticRatio=1.2",
                                      *e_plus.overrides, *supply_overrides(derived)), "all"))
    return out


REALISTIC_LABEL = "all together: backlash 1 deg, load 10 N.m, breakaway 1.2, E +2 %, supply -10 %"


def moving_overrides(tau_l: float) -> tuple[str, ...]:
    """moving_sine at load tau_l: the joint motor's holding torque tau_l / (N eta) (0.05 N.m at the file's 2 N.m)
    keeps the link swinging about the same place while the 0.5 N.m sine drives it back and forth."""
    hold = tau_l / (plant_default("reducer.ratio") * plant_default("reducer.eta"))
    return (f"plant.tau_L={tau_l!r}", f"motor.offset={hold!r}")
