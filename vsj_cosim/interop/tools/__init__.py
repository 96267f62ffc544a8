"""Third-party co-simulation engines that run an exported SSP package: one module per engine.

Each module exposes `run_ssp(ssp_path, *, record, start_time=None, stop_time=None, step=None)
-> EngineResult`; a missing engine raises EngineNotInstalled naming the package to install
(`pip install 'vsj-cosim[interop]'`). `get_engine(name)` imports one lazily.
"""
from __future__ import annotations

from ...result import RunResult

import ctypes.util
import importlib
import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING


if TYPE_CHECKING:
    import numpy as np

    from ..ssp import SspSystem

ENGINES = {"ecos": "ecos", "libcosim": "libcosim", "fmpy-ssp": "fmpy_ssp"}


class EngineNotInstalled(RuntimeError):
    """The engine's Python package (or a system library it needs) is missing."""

    def __init__(self, engine: str, install: str, detail: str = ""):
        self.engine = engine
        self.install = install
        self.detail = detail
        super().__init__(f"{engine} is not available: install it with `{install}`"
                         + (f" ({detail})" if detail else ""))

    def __reduce__(self):  # raised in the engine's child process, re-raised in the caller
        return (type(self), (self.engine, self.install, self.detail))


class EngineError(RuntimeError):
    """The engine ran but failed, or an FMU reported an error the engine did not stop on."""


# The tools' results are the master's one result type (engine = the tool, version = its version).
EngineResult = RunResult


def require(module: str, engine: str, install: str) -> None:
    """Fail early, with the install hint, when `module` cannot be found -- without importing it:
    the engines' native libraries (libecosc, libcosimc with its bundled FMI Library and boost) must
    not be loaded into the caller's process, where they crashed other FMU code (segfault)."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # ValueError: sys.modules[module] is None
        found = False
    if not found:
        raise EngineNotInstalled(engine, install, f"no module named '{module}'")


# System libraries an engine's wheel links but does not bundle: (soname stem for ctypes.util.find_library, install hint).
SYSTEM_LIBRARIES = {"ecos": ("tbb", "apt-get install libtbb12")}
PYTHON_MODULES = {"ecos": "ecospy", "libcosim": "libcosimpy", "fmpy-ssp": "fmpy"}


def unavailable(name: str) -> str | None:
    """Why engine `name` cannot run on this machine (missing package or system library), or None.
    Checked without importing the engine: its native libraries must stay out of this process."""
    module = PYTHON_MODULES[name]
    try:
        if importlib.util.find_spec(module) is None:
            return f"{name}: Python package '{module}' is not installed (pip install 'vsj-cosim[interop]')"
    except (ImportError, ValueError):
        return f"{name}: Python package '{module}' cannot be imported"
    if name in SYSTEM_LIBRARIES:
        stem, hint = SYSTEM_LIBRARIES[name]
        if ctypes.util.find_library(stem) is None:
            return f"{name}: the system library lib{stem} that its wheel links is missing ({hint})"
    return None


def require_system_libraries(name: str, engine: str) -> None:
    reason = unavailable(name)
    if reason and name in SYSTEM_LIBRARIES and "system library" in reason:
        raise EngineNotInstalled(engine, SYSTEM_LIBRARIES[name][1], reason)


def get_engine(name: str) -> ModuleType:
    if name not in ENGINES:
        raise ValueError(f"unknown engine '{name}': expected one of {', '.join(ENGINES)}")
    return importlib.import_module(f"{__name__}.{ENGINES[name]}")


def step_count(start: float, stop: float, step: float, engine: str, notes: list[str]) -> int:
    """Number of full fixed steps from start to stop. A stop time that is not a multiple of the step
    cannot be reached by these fixed-step engines (they overshoot or stop short): stop at the last
    full step, and say so instead of silently running past the stop time."""
    if not (step > 0 and math.isfinite(step)):
        raise ValueError(f"communication step must be a positive number, got {step!r}")
    span = stop - start
    n = round(span / step)
    if abs(n * step - span) > 1e-9 * step:
        n = math.floor(span / step + 1e-9)
        notes.append(f"stop time {stop!r} is not a multiple of the step {step!r} from {start!r}: "
                     f"{engine} takes fixed steps only, so it stopped at t = {start + n * step!r} "
                     f"({n} steps) instead of overshooting to {start + (n + 1) * step!r}")
    if n < 1:
        raise ValueError(f"stop time {stop!r} is less than one step {step!r} after the start {start!r}")
    return n


def experiment(ssp_path: Path, start_time: float | None, stop_time: float | None, step: float | None
               ) -> tuple["SspSystem", float, float, float]:
    """(the parsed package, start, stop, step): each argument given overrides the package's own value."""
    from ..ssp import read_ssp  # noqa: PLC0415 - keeps `import vsj_cosim.interop.tools` free of fmpy

    system = read_ssp(Path(ssp_path))
    start = system.start_time if start_time is None else start_time
    stop = system.stop_time if stop_time is None else stop_time
    h = system.step if step is None else step
    if stop is None or h is None:
        raise ValueError(f"{ssp_path}: no stop time / step in the SSP; pass them explicitly")
    return system, start, stop, h


def split_name(name: str) -> tuple[str, str]:
    inst, sep, var = name.partition(".")
    if not sep or not inst or not var:
        raise ValueError(f"recorded variable '{name}' is not of the form instance.variable")
    return inst, var
