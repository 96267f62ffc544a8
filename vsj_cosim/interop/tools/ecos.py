"""ECOS (PyPI `ecospy`) running an exported SSP package.

ECOS semantics, from its sources (fixed_step_algorithm.cpp, simulation.cpp): every instance sets its
inputs, steps and reads its outputs (in parallel), then all connections transfer and the new input
values are written at once -- a Jacobi scheme, like our master's "jacobi". Its step size is an
argument; it reads no step from the SSP file. SSP parameter bindings form named parameter sets that
are applied only when one is named at init. ECOS does NOT stop when an FMU returns fmi2Error: it logs
the message and steps on, so this wrapper captures the native log and raises EngineError when an
FMU reported an error.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from . import (EngineError, EngineNotInstalled, EngineResult, RunResult, experiment, require, require_system_libraries, split_name,
               step_count)
from ._capture import native_output
from ._isolate import run_in_child

INSTALL = "pip install ecospy  (and on Debian/Ubuntu: apt-get install libtbb12)"
# ECOS logs an FMU's fmi2Error message at *debug* level only and carries on (checked with ecospy
# 0.7.2: init() still returns True); the wrapper therefore runs ECOS at debug level and scans the log.
FMU_ERROR = re.compile(r"\bfmi2(Error|Fatal|Discard)\b|\[(error|critical)\]")


def _import():
    try:
        from ecospy import EcosLib, EcosSimulation
    except ImportError as exc:  # the package, or libtbb.so.12 that libecosc.so links against
        detail = str(exc)
        raise EngineNotInstalled("ECOS", INSTALL, detail) from None
    except OSError as exc:
        raise EngineNotInstalled("ECOS", INSTALL, str(exc)) from None
    return EcosLib, EcosSimulation


def version() -> str:
    EcosLib, _ = _import()
    return f"ecospy {str(EcosLib.version()).lstrip('v')}"


def run_ssp(ssp_path: Path, *, record: list[str], start_time: float | None = None,
            stop_time: float | None = None, step: float | None = None) -> EngineResult:
    """Run in a child process, so that native state (TBB threads, loaded FMU libraries, log sinks)
    never mixes with the caller's FMU instances."""
    require("ecospy", "ECOS", INSTALL)  # the import itself happens in the child
    require_system_libraries("ecos", "ECOS")
    return run_in_child(__name__, "run_here", dict(ssp_path=Path(ssp_path), record=list(record),
                                                   start_time=start_time, stop_time=stop_time, step=step))


def run_here(ssp_path: Path, *, record: list[str], start_time: float | None = None,
             stop_time: float | None = None, step: float | None = None) -> EngineResult:
    EcosLib, EcosSimulation = _import()
    system, start, stop, h = experiment(ssp_path, start_time, stop_time, step)
    notes: list[str] = []
    n = step_count(start, stop, h, "ECOS", notes)
    set_names = sorted({name for c in system.components.values() for name in c.parameter_sets})
    if len(set_names) > 1:
        raise EngineError(f"{ssp_path}: ECOS applies one named parameter set, the package binds "
                          f"{set_names}")
    readers = _readers(system, record)
    log: list[str] = []
    times = np.empty(n + 1)
    values = {name: np.empty(n + 1) for name in record}
    EcosLib.set_log_level("debug")
    with native_output(log):
        sim = EcosSimulation(ssp_path=str(Path(ssp_path).resolve()), step_size=h)
        try:
            if not sim.init(start, set_names[0] if set_names else None):
                raise EngineError(f"ECOS failed to initialize: {EcosLib.get_last_error()}")
            t = start
            for k in range(n + 1):
                if k:
                    t = sim.step(1)
                times[k] = t
                for name, (ident, get) in readers.items():
                    values[name][k] = get(sim, ident)
            sim.terminate()
        finally:
            sim.free()
    errors = list(dict.fromkeys(line for line in log if _is_fmu_error(line)))
    if errors:
        raise EngineError("ECOS kept stepping after an FMU reported an error; ECOS log:\n  "
                          + "\n  ".join(errors[:20]))
    if set_names:
        notes.append(f"parameter set '{set_names[0]}' applied at init")
    return RunResult(time=times, values=values, engine="ecos", version=version(), notes=notes,
                     input_sampling="after-transfer", log=log)


def _is_fmu_error(line: str) -> bool:
    return FMU_ERROR.search(line) is not None


def _readers(system, record: list[str]) -> dict:
    """Per recorded variable: the ECOS identifier "inst::var" and a getter of the right type.
    The type comes from the FMU's model description (ECOS's getters are typed)."""
    from ...fmi.fmus import model_description
    from ..ssp import extract_dir
    root = extract_dir(system.path)
    types: dict[str, dict[str, str]] = {}
    out = {}
    for name in record:
        inst, var = split_name(name)
        if inst not in system.components:
            raise ValueError(f"recorded variable '{name}': no component '{inst}' in {system.path}")
        if inst not in types:
            md = model_description(root / system.components[inst].source)
            types[inst] = {v.name: v.type for v in md.modelVariables}
        typ = types[inst].get(var)
        if typ is None:
            raise ValueError(f"recorded variable '{name}': {inst} has no variable '{var}'")
        get = {"Real": lambda s, i: s.get_real(i), "Integer": lambda s, i: float(s.get_integer(i)),
               "Enumeration": lambda s, i: float(s.get_integer(i)),
               "Boolean": lambda s, i: float(s.get_bool(i))}.get(typ)
        if get is None:
            raise ValueError(f"recorded variable '{name}' has type {typ}, which cannot be compared")
        out[name] = (f"{inst}::{var}", get)
    return out
