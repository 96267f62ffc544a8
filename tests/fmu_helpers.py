"""fmpy plumbing shared by the tests: extract an FMU (and read its build fingerprint), drive one FMI 2.0
co-simulation instance by variable name with every logged message kept, and rebuild an FMU's binary
from its own sources/ with `fmpy compile`."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest
from fmpy import extract, platform, read_model_description, sharedLibraryExtension
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)
from fmpy.model_description import ModelDescription


def unzip(fmu: Path | str, folder: Path | str) -> str:
    """Extract `fmu` into `folder` (which may exist); returns the folder as fmpy wants it."""
    return extract(str(fmu), unzipdir=str(folder))


def build_fingerprint(unzipdir: Path | str) -> str:
    """MODEL_FINGERPRINT of an extracted FMU of ours, from its sources/model_id.h (vsj_cosim.fmubuild.fingerprint)."""
    text = (Path(unzipdir) / "sources" / "model_id.h").read_text()
    return re.search(r'#define MODEL_FINGERPRINT "([0-9a-f]{64})"', text).group(1)


@dataclass
class LogRecord:
    status: int
    category: str
    message: str


class Slave:
    """One co-simulation instance of an extracted FMU. Variables are set and read by name ("a__b" in a
    keyword stands for "a.b"); `messages` collects every message the FMU logs."""

    def __init__(self, unzipdir: Path | str, name: str = "instance", md: ModelDescription | None = None,
                 logging_on: bool = False, guid: str | None = None) -> None:
        self.md = md if md is not None else read_model_description(str(unzipdir))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[LogRecord] = []
        self.time = 0.0
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)

        def logger(_env, _name, status, category, message):  # noqa: ANN001 - ctypes callback
            self.messages.append(LogRecord(int(status), (category or b"").decode(), (message or b"").decode()))

        # the ctypes objects must live as long as the instance
        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks = fmi2CallbackFunctions(logger=self._logger,
                                                allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
                                                freeMemory=fmi2CallbackFreeMemoryTYPE(free))
        if guid is not None:
            self.fmu.guid = guid
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def enter_initialization(self, start: float = 0.0, stop: float | None = None, **params: float | int) -> None:
        """setupExperiment, enterInitializationMode, then set `params`; the instance stays in initialization mode."""
        self.fmu.setupExperiment(startTime=start, stopTime=stop)
        self.time = start
        self.fmu.enterInitializationMode()
        self.set(**params)

    def initialize(self, start: float = 0.0, stop: float | None = None, **params: float | int) -> None:
        self.enter_initialization(start, stop, **params)
        self.fmu.exitInitializationMode()

    def set(self, **values: float | int | bool) -> None:
        for name, value in values.items():
            name = name.replace("__", ".")
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif kind in ("Integer", "Enumeration"):
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def get(self, name: str) -> float:
        """The value of `name` as a float, whatever its FMI type."""
        kind = self.types[name]
        if kind == "Real":
            return self.fmu.getReal([self.vr[name]])[0]
        if kind in ("Integer", "Enumeration"):
            return float(self.fmu.getInteger([self.vr[name]])[0])
        return float(self.fmu.getBoolean([self.vr[name]])[0])

    def reals(self, *names: str) -> list[float]:
        return self.fmu.getReal(self.refs(*names))

    def flag(self, name: str) -> bool:
        return bool(self.fmu.getBoolean([self.vr[name]])[0])

    def refs(self, *names: str) -> list[int]:
        return [self.vr[n] for n in names]

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def errors(self) -> list[str]:
        return [m.message for m in self.messages if m.status >= 3]

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def fmpy_compiled_copy(fmu: Path, folder: Path) -> Path:
    """A copy of `fmu` in `folder` whose binary `fmpy compile` (CMake, Release, all warnings as errors)
    rebuilt from the FMU's own sources/ alone. The copy leaves out binaries/: CMake's install step
    would otherwise keep an extracted binary whose time stamp equals the new one's to the second."""
    if not shutil.which("cmake"):
        pytest.skip("cmake is not installed: fmpy compile needs it")
    rebuilt = folder / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error", str(rebuilt)],
                   check=True, capture_output=True)
    identifier = read_model_description(str(fmu)).coSimulation.modelIdentifier
    binary = f"binaries/{platform}/{identifier}{sharedLibraryExtension}"
    with zipfile.ZipFile(fmu) as a, zipfile.ZipFile(rebuilt) as b:
        assert a.read(binary) != b.read(binary)  # the binary really was rebuilt
    return rebuilt
