"""fmpy plumbing for the FMI 3.0 builds: the FMU folder (VSJ_FMU3_DIR points it at the sanitized
build), one FMU3Slave instance driven by variable name with every logged message kept, and a
version-neutral co-simulation instance (FMI 2.0 or 3.0) for comparing the two builds and for test
bodies that serve both versions (FMU state, reset, logging)."""
from __future__ import annotations

import contextlib
import ctypes
import os
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from fmu_helpers import LogRecord, Slave

from vsj_cosim import fmubuild


def fmi3_dir() -> Path:
    override = os.environ.get("VSJ_FMU3_DIR")
    return Path(override) if override else fmubuild.default_out(fmi_version=3)


def fmi3_fmu(name: str) -> Path:
    """Path of the FMI 3.0 FMU `name`, built first unless VSJ_FMU3_DIR points at a prebuilt folder."""
    if not os.environ.get("VSJ_FMU3_DIR"):
        fmubuild.build_all([name], log=lambda _msg: None, fmi_version=3)
    return fmi3_dir() / f"{name}.fmu"


class Slave3:
    """One FMI 3.0 co-simulation instance of an extracted FMU (the FMI 3.0 twin of fmu_helpers.Slave):
    variables by name ("a__b" in a keyword is "a.b"), `messages` collects every logged message."""

    def __init__(self, unzipdir: str, name: str = "instance", token: str | None = None, **instantiate: bool) -> None:
        self.md = read_model_description(unzipdir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[LogRecord] = []
        self.time = 0.0
        self.fmu = FMU3Slave(guid=token or self.md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)

        def logger(_env, status, category, message):  # noqa: ANN001 - ctypes callback
            self.messages.append(LogRecord(int(status), (category or b"").decode(), (message or b"").decode()))

        self.fmu.instantiate(logMessage=logger, **instantiate)

    def enter(self, start: float = 0.0, stop: float | None = None, **params: float | int | bool) -> None:
        """Start values in the instantiated state, then enter initialization mode."""
        self.set(**params)
        self.fmu.enterInitializationMode(startTime=start, stopTime=stop)
        self.time = start

    def initialize(self, start: float = 0.0, stop: float | None = None, **params: float | int | bool) -> None:
        self.enter(start, stop, **params)
        self.fmu.exitInitializationMode()

    def set(self, **values: float | int | bool) -> None:
        for name, value in values.items():
            name = name.replace("__", ".")
            kind, vr = self.types[name], [self.vr[name]]
            if kind == "Float64":
                self.fmu.setFloat64(vr, [float(value)])
            elif kind == "Int32":
                self.fmu.setInt32(vr, [int(value)])
            elif kind == "Enumeration":
                self.fmu.setInt64(vr, [int(value)])
            else:
                self.fmu.setBoolean(vr, [bool(value)])

    def get(self, name: str) -> float:
        kind, vr = self.types[name], [self.vr[name]]
        getter = {"Float64": self.fmu.getFloat64, "Int32": self.fmu.getInt32, "Enumeration": self.fmu.getInt64,
                  "Boolean": self.fmu.getBoolean}[kind]
        return float(getter(vr)[0])

    def step(self, h: float) -> tuple[bool, bool, bool, float]:
        out = self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h
        return out

    def errors(self) -> list[str]:
        return [m.message for m in self.messages if m.status >= 3]

    def close(self) -> None:
        with contextlib.suppress(FMICallException):  # terminate is illegal in some states misuse tests reach
            self.fmu.terminate()
        self.fmu.freeInstance()


# fmpy's names of the FMU state calls, and the C functions' (in logged messages), by FMI version
STATE_CALLS = {2: ("getFMUstate", "setFMUstate", "freeFMUstate", "serializeFMUstate", "deSerializeFMUstate"),
               3: ("getFMUState", "setFMUState", "freeFMUState", "serializeFMUState", "deserializeFMUState")}


class AnyVersion:
    """The same instance calls for an FMI 2.0 (fmu_helpers.Slave) or FMI 3.0 (Slave3) instance:
    start values by name, initialize, step, read values by name, FMU states; `messages` is the
    instance's log."""

    def __init__(self, unzipdir: str, fmi_version: int, name: str) -> None:
        self.fmi_version = fmi_version
        self.slave = Slave3(unzipdir, name) if fmi_version == 3 else Slave(unzipdir, name)
        self.fmu = self.slave.fmu
        self.md = self.slave.md
        self.messages = self.slave.messages
        self._get, self._set, self._free, self._serialize, self._deserialize = (
            getattr(self.fmu, n) for n in STATE_CALLS[fmi_version])

    def c_name(self, function: str) -> str:
        """The C name of an FMI function as this version spells it: "DoStep" -> "fmi2DoStep",
        "DeserializeFMUState" -> "fmi2DeSerializeFMUstate" / "fmi3DeserializeFMUState"."""
        if self.fmi_version == 2:
            function = function.replace("FMUState", "FMUstate").replace("Deserialize", "DeSerialize")
        return f"fmi{self.fmi_version}{function}"

    def initialize(self, **params: float | int) -> None:
        if self.fmi_version == 3:
            self.slave.initialize(**params)
        else:
            self.slave.fmu.setupExperiment(startTime=0.0)
            self.slave.set(**params)
            self.slave.fmu.enterInitializationMode()
            self.slave.fmu.exitInitializationMode()

    def set(self, **values: float | int) -> None:
        self.slave.set(**values)

    def get(self, *names: str) -> list[float]:
        return [self.slave.get(n) for n in names]

    def step(self, t: float, h: float) -> None:
        self.slave.fmu.doStep(t, h)

    def get_state(self, into: ctypes.c_void_p | None = None) -> ctypes.c_void_p:
        """A new FMU state, or the instance's state copied into the existing state `into`."""
        if into is None:
            return self._get()
        getattr(self.fmu, self.c_name("GetFMUState"))(self.fmu.component, ctypes.byref(into))
        return into

    def set_state(self, state: ctypes.c_void_p) -> None:
        self._set(state)

    def free_state(self, state: ctypes.c_void_p) -> None:
        self._free(state)

    def deserialize(self, data: bytes) -> ctypes.c_void_p:
        return self._deserialize(data)

    def serialized(self) -> bytes:
        """The instance's current state, serialized (the state itself freed)."""
        state = self._get()
        data = self._serialize(state)
        self._free(state)
        return data

    def close(self) -> None:
        self.slave.close()
