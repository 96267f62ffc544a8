"""libcosim (PyPI `libcosimpy`) running an exported SSP package.

libcosim semantics, from its sources (fixed_step_algorithm.cpp, ssp_parser.cpp): the communication
step is read from the annotation com.opensimulationplatform <osp:FixedStepAlgorithm baseStepSize>
in ssd:DefaultExperiment (or given here); all simulators step in parallel, then outputs are
transferred: a Jacobi scheme. Initialization propagates initial outputs to inputs before the first
step, like our master. Observers sample every variable right after doStep, before the transfer, so a
recorded connected input at t_k shows the value it had during the step that ended at t_k
(input_sampling = "before-transfer"). Time is integer nanoseconds, so t_k = k*h exactly. An FMU's
fmi2Error makes the step fail, which this wrapper turns into EngineError.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from . import EngineError, EngineNotInstalled, EngineResult, RunResult, experiment, require, split_name, step_count
from ._isolate import run_in_child

INSTALL = "pip install libcosimpy"
NANO = 1_000_000_000


def _import():
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy._internal import get_last_error_message, libcosimc
    except (ImportError, OSError) as exc:
        raise EngineNotInstalled("libcosim", INSTALL, str(exc)) from None
    return CosimExecution, CosimObserver, CosimVariableType, CosimLogLevel, log_output_level, \
        get_last_error_message, libcosimc


class _Version(ctypes.Structure):
    _fields_ = [("major", ctypes.c_int), ("minor", ctypes.c_int), ("patch", ctypes.c_int)]


def version() -> str:
    *_, libcosimc = _import()
    from importlib.metadata import version as dist_version
    fn = libcosimc().cosim_libcosim_version
    fn.restype = _Version
    v = fn()
    return f"libcosimpy {dist_version('libcosimpy')} (libcosim {v.major}.{v.minor}.{v.patch})"


def run_ssp(ssp_path: Path, *, record: list[str], start_time: float | None = None,
            stop_time: float | None = None, step: float | None = None) -> EngineResult:
    """Run in a child process: libcosim aborts the process when an FMU fails to initialize."""
    require("libcosimpy", "libcosim", INSTALL)  # the import itself happens in the child
    return run_in_child(__name__, "run_here", dict(ssp_path=Path(ssp_path), record=list(record),
                                                   start_time=start_time, stop_time=stop_time, step=step))


def run_here(ssp_path: Path, *, record: list[str], start_time: float | None = None,
             stop_time: float | None = None, step: float | None = None) -> EngineResult:
    (CosimExecution, CosimObserver, CosimVariableType, CosimLogLevel, log_output_level,
     last_error, _lib) = _import()
    system, start, stop, h = experiment(ssp_path, None, stop_time, step)
    if start_time is not None and start_time != start:
        raise ValueError("libcosim takes the start time from the SSP's DefaultExperiment; "
                         f"export the scenario with start time {start_time}")
    notes: list[str] = []
    n = step_count(start, stop, h, "libcosim", notes)
    h_ns = round(h * NANO)
    if abs(h_ns / NANO - h) > 1e-12 * h:
        notes.append(f"libcosim counts time in integer nanoseconds: step {h!r} s runs as {h_ns} ns")
    log: list[str] = []  # the parent collects this process's output
    log_output_level(CosimLogLevel.WARNING)
    # The SSP's own OSP annotation gives the step unless one is passed (then it must agree).
    execution = CosimExecution.from_ssp_file(str(Path(ssp_path).resolve()),
                                             None if step is None else h_ns)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    getters = _getters(execution, observer, CosimVariableType, record)
    times = np.empty(n + 1)
    values = {name: np.full(n + 1, np.nan) for name in record}
    # libcosim initializes inside the first step; the t0 sample comes from a time-series
    # observer's step-0 entry (Real and Integer only: it cannot sample Booleans).
    series = CosimObserver.create_time_series()
    execution.add_observer(series)
    for name, (index, ref, typ, _) in getters.items():
        if typ in (CosimVariableType.REAL, CosimVariableType.INTEGER):
            series.start_time_series(index, ref, typ)
    for k in range(1, n + 1):
        if not execution.step(1):
            raise EngineError(f"libcosim step {k} (t = {start + (k - 1) * h:.9g} s) failed: "
                              f"{last_error()}\n  " + "\n  ".join(log[-20:]))
        times[k] = execution.status().current_time / NANO  # absolute time, in ns
        for name, (_, _, _, get) in getters.items():
            values[name][k] = get()
    times[0] = start
    for name, (index, ref, typ, _) in getters.items():
        if typ in (CosimVariableType.REAL, CosimVariableType.INTEGER):
            values[name][0] = _first_sample(series, index, ref, typ, CosimVariableType)
    missing = [name for name, (_, _, typ, _) in getters.items() if typ == CosimVariableType.BOOLEAN]
    if missing:
        notes.append("libcosim's time-series observer cannot sample Booleans: no t0 sample for "
                     + ", ".join(missing))
    execution.stop()
    return RunResult(time=times, values=values, engine="libcosim", version=version(), notes=notes,
                     input_sampling="before-transfer", log=log)


def _first_sample(series, index: int, ref: int, typ, VT) -> float:
    # Called through ctypes directly: libcosimpy 0.0.6 trims the returned arrays by counting step
    # numbers equal to 0, which drops the legitimate step-0 sample.
    *_, libcosimc = _import()
    fn = getattr(libcosimc(), "cosim_observer_slave_get_real_samples" if typ == VT.REAL
                 else "cosim_observer_slave_get_integer_samples")
    ctype = ctypes.c_double if typ == VT.REAL else ctypes.c_int
    vals, steps, times = (ctype * 1)(), (ctypes.c_int64 * 1)(), (ctypes.c_int64 * 1)()
    fn.restype = ctypes.c_int64
    got = fn(series.ptr(), ctypes.c_int(index), ctypes.c_uint32(ref), ctypes.c_int64(0),
             ctypes.c_size_t(1), vals, steps, times)
    if got != 1 or steps[0] != 0:
        raise EngineError(f"libcosim returned no step-0 sample for slave {index} variable {ref}")
    return float(vals[0])


def _getters(execution, observer, VT, record: list[str]) -> dict:
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    variables: dict[int, dict] = {}
    out = {}
    for name in record:
        inst, var = split_name(name)
        if inst not in slaves:
            raise ValueError(f"recorded variable '{name}': libcosim has no slave '{inst}'")
        index = slaves[inst]
        if index not in variables:
            variables[index] = {v.name.decode(): v for v in execution.slave_variables(index)}
        desc = variables[index].get(var)
        if desc is None:
            raise ValueError(f"recorded variable '{name}': slave {inst} has no variable '{var}'")
        typ = VT(desc.type)
        ref = desc.reference
        if typ == VT.REAL:
            def get(i=index, r=ref):
                return observer.last_real_values(i, [r])[0]
        elif typ == VT.INTEGER:
            def get(i=index, r=ref):
                return float(observer.last_integer_values(i, [r])[0])
        elif typ == VT.BOOLEAN:
            def get(i=index, r=ref):
                return float(observer.last_boolean_values(i, [r])[0])
        else:
            raise ValueError(f"recorded variable '{name}' has type {typ.name}, which cannot be compared")
        out[name] = (index, ref, typ, get)
    return out
