"""A thin fmpy driver for the VSJPlant FMU used by the plant tests: open an instance with a
message-capturing logger, set parameters, step with piecewise-constant inputs, record outputs."""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

# Outputs every dynamics test reads; the Boolean/Integer outputs are read separately.
REAL_OUTPUTS = ["phi_1", "phi_2", "w_1", "w_2", "psi", "tau_J", "theta_R", "w_R", "l", "K", "F_B", "tau_f",
                "tau_spring", "tau_stop", "w_M", "E_kin", "E_spring", "W_M", "W_R", "W_L", "E_diss", "W_param"]
INT_OUTPUTS = ["theta_R_stop", "psi_stop"]


@dataclass
class LogRecord:
    status: int
    category: str
    message: str


@dataclass
class Plant:
    """One FMU instance. `messages` collects every logged message (status, category, text)."""
    fmu: FMU2Slave
    vr: dict[str, int]
    types: dict[str, str]
    messages: list[LogRecord] = field(default_factory=list)
    time: float = 0.0

    def set(self, **values: float | int | bool) -> None:
        for name, value in values.items():
            name = name.replace("__", ".")
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def get(self, name: str) -> float:
        kind = self.types[name]
        if kind == "Real":
            return self.fmu.getReal([self.vr[name]])[0]
        if kind == "Integer":
            return float(self.fmu.getInteger([self.vr[name]])[0])
        return float(self.fmu.getBoolean([self.vr[name]])[0])

    def outputs(self) -> dict[str, float]:
        values = self.fmu.getReal([self.vr[n] for n in REAL_OUTPUTS])
        out = dict(zip(REAL_OUTPUTS, values))
        out.update(zip(INT_OUTPUTS, map(float, self.fmu.getInteger([self.vr[n] for n in INT_OUTPUTS]))))
        out["crank_stuck"] = float(self.fmu.getBoolean([self.vr["crank_stuck"]])[0])
        return out

    def initialize(self, start: float = 0.0, **parameters: float | int) -> None:
        self.fmu.setupExperiment(startTime=start)
        self.time = start
        self.set(**parameters)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def run(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """Step from the current time through `times` (increasing, times[0] = now); outputs at each."""
        rows = [self.outputs()]
        for k in range(1, len(times)):
            self.fmu.doStep(currentCommunicationPoint=times[k - 1], communicationStepSize=times[k] - times[k - 1])
            self.time = times[k]
            rows.append(self.outputs())
        return {name: np.array([r[name] for r in rows]) for name in rows[0]}

    def errors(self) -> list[str]:
        return [m.message for m in self.messages if m.status >= 3]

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
        extract(str(fmu_path), str(self.dir))
        self.md = read_model_description(str(self.dir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.variables = {v.name: v for v in self.md.modelVariables}

    def open(self, name: str = "plant", logging_on: bool = False, guid: str | None = None) -> Plant:
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self.dir),
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        plant = Plant(fmu=fmu, vr=self.vr, types=self.types)

        def logger(_env, _name, status, category, message):  # noqa: ANN001 - ctypes callback
            plant.messages.append(LogRecord(int(status), (category or b"").decode(), (message or b"").decode()))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        plant._callbacks = callbacks  # keep the ctypes objects alive as long as the instance  # type: ignore[attr-defined]
        plant._logger = logger  # type: ignore[attr-defined]
        if guid is not None:
            fmu.guid = guid
        fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
        return plant

    def cleanup(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)
