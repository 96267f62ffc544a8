"""A thin fmpy driver for the VSJPlant FMU used by the plant tests: open an instance with a
message-capturing logger, set parameters, step with piecewise-constant inputs, record outputs."""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import math

import numpy as np
from fmpy import read_model_description

import plant_oracle as o
from fmu_helpers import LogRecord, Slave, unzip

__all__ = ["BOOL_OUTPUTS", "IDEAL_DRIVE", "INT_OUTPUTS", "LogRecord", "Plant", "PlantFactory", "REAL_OUTPUTS",
           "crank_case", "joined", "run_segments"]

# The paper's unlimited torque source (adjMotor.drive = ideal); the FMU's default is the rated DC motor.
# Tests whose premise is Eq. 30 as printed (the oracle's ideal drive, torques beyond the motor's speed
# limit) set it explicitly.
IDEAL_DRIVE = {"adjMotor__drive": 1}

# Outputs every dynamics test reads; the Boolean/Integer outputs are read separately.
REAL_OUTPUTS = ["phi_1", "phi_2", "w_1", "w_2", "psi", "tau_J", "theta_R", "w_R", "l", "K", "F_B", "tau_f",
                "tau_spring", "tau_stop", "w_M", "E_kin", "E_spring", "W_M", "W_R", "W_L", "E_diss", "W_param",
                "theta_R_meas", "theta_Rm", "w_Rm", "tau_Rm", "tau_Rm_max", "tau_Rm_min", "i_M", "v_M", "W_el", "E_cu"]
INT_OUTPUTS = ["theta_R_stop", "psi_stop"]
BOOL_OUTPUTS = ["crank_stuck", "drive_saturated", "gear_free"]


def crank_case(plant) -> None:  # noqa: ANN001 - anything with initialize(**parameters): Plant, AnyVersion
    """Initialized for a run with every kind of internal state: stick-slip of the crank under load
    (the spring pre-deflected to carry tau_L), then an end stop when the crank drive reverses. Eq. 29's lever
    L3 (clamp.lever = 1), for which the 0.112 N.m drive was chosen."""
    theta = math.radians(150)
    plant.initialize(theta_R_start=theta, phi_1_start=o.deflection_for_torque(20.0, o.length(theta)), tau_M=0.5,
                     tau_L=20.0, tau_R=0.112, solver__tolerance=1e-8, clamp__lever=1, **IDEAL_DRIVE)


class Plant(Slave):
    """One VSJPlant instance. `messages` collects every logged message (status, category, text)."""

    def outputs(self) -> dict[str, float]:
        values = self.fmu.getReal([self.vr[n] for n in REAL_OUTPUTS])
        out = dict(zip(REAL_OUTPUTS, values))
        out.update(zip(INT_OUTPUTS, map(float, self.fmu.getInteger([self.vr[n] for n in INT_OUTPUTS]))))
        flags = self.fmu.getBoolean([self.vr[n] for n in BOOL_OUTPUTS])
        out.update(zip(BOOL_OUTPUTS, map(float, flags)))
        return out

    def initialize(self, start: float = 0.0, stop: float | None = None, **parameters: float | int) -> None:
        """Unlike Slave.initialize, the parameters are set before enterInitializationMode (as a master
        setting start values in the instantiated state does)."""
        self.fmu.setupExperiment(startTime=start, stopTime=stop)
        self.time = start
        self.set(**parameters)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def run(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """Step from the current time through `times` (increasing, times[0] = now); outputs at each."""
        rows = [self.outputs()]
        for k in range(1, len(times)):
            self.fmu.doStep(currentCommunicationPoint=times[k - 1], communicationStepSize=times[k] - times[k - 1])
            self.time = times[k]
            rows.append(self.outputs())
        return {name: np.array([r[name] for r in rows]) for name in rows[0]}

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - terminate is illegal in some states the misuse tests reach
            pass
        self.fmu.freeInstance()


class PlantFactory:
    """Extracts the FMU once and opens any number of instances of it."""

    def __init__(self, fmu_path: Path) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix="vsjplant_"))
        unzip(fmu_path, self.dir)
        self.md = read_model_description(str(self.dir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.variables = {v.name: v for v in self.md.modelVariables}

    def open(self, name: str = "plant", logging_on: bool = False, guid: str | None = None) -> Plant:
        return Plant(self.dir, name, md=self.md, logging_on=logging_on, guid=guid)

    def cleanup(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def run_segments(plant: Plant, schedule: list[tuple[float, float]], dt: float) -> list[dict[str, np.ndarray]]:
    """Piecewise-constant tau_R: (tau_R, duration) segments from the plant's current time, sampled
    every dt. Each segment's first sample repeats the previous segment's last one; every segment
    carries its times "t" and its command "tau_R"."""
    segments, t0 = [], plant.time
    for tau_R, duration in schedule:
        t = t0 + np.arange(int(round(duration / dt)) + 1) * dt
        plant.set(tau_R=tau_R)
        seg = plant.run(t)
        seg["t"], seg["tau_R"] = t, np.full(len(t), tau_R)
        segments.append(seg)
        t0 = t[-1]
    return segments


def joined(segments: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The segments as one record, without the repeated first samples."""
    return {k: np.concatenate([s[k] if i == 0 else s[k][1:] for i, s in enumerate(segments)]) for k in segments[0]}
