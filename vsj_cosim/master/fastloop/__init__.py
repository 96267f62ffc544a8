"""The compiled stepper (backend "c") over fmpy-loaded FMI 1.0, 2.0 and 3.0 co-simulation slaves.

fmpy still extracts, loads, instantiates and initializes the FMUs; run_plan then steps them in C,
calling each FMU's fmi2DoStep / fmi2Get* / fmi2Set* (fmi1..., fmi3DoStep / fmi3GetFloat64 ...) through
function pointers taken from the slave's shared library, and records into a numpy array. Its pure-Python twin is the master's
Python backend (vsj_cosim.master.step_python over vsj_cosim.master.layout): the same plan
(vsj_cosim.master.plan.compile_plan, mirrored in fastloop.c), the same calls in the same order,
the same result bit for bit (tests/master/test_master_engine.py).

Python API (what vsj_cosim.master.run calls):

    from vsj_cosim.master.fastloop import run_plan, LoopResult, LoopError

    result = run_plan(
        slaves,                  # Sequence[fmpy.fmi2.FMU2Slave], instantiated and initialized
                                 #   (fmi2ExitInitializationMode done); index i = position here
        connections,             # Sequence[(src_index, src_vr, dst_index, dst_vr, kind)], kind one of
                                 #   vsj_cosim.fmi.types.KINDS ("Real", "Integer", "Boolean", FMI 3.0's
                                 #   "Float32", "Int8" .. "UInt64"; "Enumeration" = Integer), or a pair
                                 #   (source kind, destination kind) sharing a store
        order,                   # Sequence[int]: every slave index once, the stepping order
        algorithm="gauss-seidel",  # or "jacobi"
        start_time=0.0,          # t_k = start_time + k * step is passed to fmi2DoStep (no drift)
        step=1e-3,               # communication step size
        n_steps=2000,            # number of communication steps
        record=[(0, vr, "Real"), ...],  # Sequence[(instance_index, vr, type)] = the columns
        out=None,                # optional preallocated float64 C-contiguous (n_steps+1, len(record))
        check_nonfinite=False,   # a NaN/Inf fetched ends the run (result.status "nonfinite")
        table=(), table_values=None,  # input-table columns (inst, vr, kind) and their (n_steps, m) values
        hook=None,               # hook(phase, position, row) -> 0: the caller's String exchange
        real_time=0.0,           # > 0: pace against the wall clock (result.pacing)
        stop=None,               # a ctypes.c_int: set non-zero (from any thread) to end the run after the
                                 #   current step (result.status "interrupted"; Ctrl-C, step_compiled.py)
    )
    result.time       # ndarray (n_steps + 1,): start_time + k * step
    result.values     # ndarray (n_steps + 1, len(record)): row 0 at start_time (before any step),
                      #   row k + 1 after step k; Integer/Boolean columns as 0/1 floats
    result.n_warnings # number of calls that returned fmi2Warning (the run goes on after those)
    result.status     # "complete", "terminated" (an FMU asked to end the run), "nonfinite" or "interrupted"

    On fmi2Discard / fmi2Error / fmi2Fatal from any call the run stops and LoopError is raised with
    .instance (slave index), .time (communication point), .function ("fmi2DoStep", "fmi2GetReal",
    ...), .status, .steps_done, .time_values / .values (rows 0..steps_done, copies).
    ValueError for a malformed plan (bad index, type, order, step).

For a Scenario: `connections, record = scenario_tables(scenario, order)` (slave i = order[i],
record columns = scenario.experiment.record), e.g. in master.run_scenario after initialization:

    slaves = [runtimes[name].slave for name in order]
    conns, rec = scenario_tables(scenario, order)
    res = run_plan(slaves, conns, range(len(order)), algorithm=scenario.experiment.algorithm, start_time=t0,
                   step=h, n_steps=n_steps, record=rec)   # LoopError -> SimulationError
    # res.values[:, j] is scenario.experiment.record[j] (cast Integer columns to int32, Boolean to bool)

Call sequence (identical in both backends; see fastloop.h):
    a value store per type; each instance "fetches" (one fmi2Get<T> per type) the sources of its
    outgoing connections then its recorded variables; "push" into d = one fmi2Set<T> per type of
    d's connected inputs, in connection order, from the store.
    before step 0: every instance fetches (in order); row 0 = the store.
    gauss-seidel: for d in order: push d -> fmi2DoStep(d, t, step, noSetFMUStatePriorToCurrentPoint=True)
                  -> fetch d
    jacobi:       push all (in order) -> fmi2DoStep all (in order) -> fetch all (in order)
    row k + 1 = the store after step k.
The initial exchange of values during initialization mode is the caller's business.

The library is compiled on first use into fastloop/ in the per-user cache (or $VSJ_FASTLOOP_DIR) with the
machine's C compiler and fmpy's FMI headers; `python -m vsj_cosim.master.fastloop` compiles it ahead.
The C loop does not go through fmpy's fmiCallLogger. The ctypes
call releases the GIL while the plan steps (FMU log messages still reach Python: ctypes callbacks
take the GIL).
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ...fmi.fmpy_adapter import function_address
from ._build import FastLoopBuildError, library_path
from ...fmi.types import FMI3_KINDS, KINDS
from ..plan import ALGORITHMS, TYPE_NAMES, LoopError, check_arguments, scenario_tables

__all__ = ["run_plan", "LoopResult", "LoopError", "FastLoopBuildError", "load_library",
           "scenario_tables", "ALGORITHMS", "TYPE_NAMES"]

N_KINDS = len(KINDS)
_FMI2_KINDS = ("Real", "Integer", "Boolean")  # fmi2Get<T>/fmi2Set<T> of the kinds 0..2


@dataclass
class LoopResult:
    """The record of a run_plan call. status "complete"; "terminated" (an FMU asked to end the run at
    `time`: `instance` is its slave index, the row of that step is the last); "nonfinite" (a NaN or Inf
    fetched at `time`, at `store_index` of the Real store; its row is the last)."""
    time: np.ndarray
    values: np.ndarray
    n_warnings: int = 0
    status: str = "complete"
    instance: int = -1
    at_time: float = 0.0
    store_index: int = -1
    pacing: dict | None = None  # real_time > 0: {"factor", "achieved", "worst_lag_s", "overruns", "steps"}


class _Instance(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("fmi_version", ctypes.c_int), ("do_step", ctypes.c_void_p),
                ("get_boolean_status", ctypes.c_void_p), ("get", ctypes.c_void_p * N_KINDS),
                ("set", ctypes.c_void_p * N_KINDS)]


class _Connection(ctypes.Structure):
    _fields_ = [("src", ctypes.c_int), ("src_vr", ctypes.c_uint), ("dst", ctypes.c_int), ("dst_vr", ctypes.c_uint),
                ("src_kind", ctypes.c_int), ("dst_kind", ctypes.c_int)]


class _Variable(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_int), ("vr", ctypes.c_uint), ("kind", ctypes.c_int)]


_HOOK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_long)


class _Plan(ctypes.Structure):
    _fields_ = [("n_instances", ctypes.c_int), ("instances", ctypes.POINTER(_Instance)),
                ("n_connections", ctypes.c_int), ("connections", ctypes.POINTER(_Connection)),
                ("n_order", ctypes.c_int), ("order", ctypes.POINTER(ctypes.c_int)),
                ("algorithm", ctypes.c_int), ("start_time", ctypes.c_double), ("step", ctypes.c_double),
                ("n_steps", ctypes.c_long), ("n_record", ctypes.c_int), ("record", ctypes.POINTER(_Variable)),
                ("check_nonfinite", ctypes.c_int), ("n_table", ctypes.c_int), ("table", ctypes.POINTER(_Variable)),
                ("table_values", ctypes.POINTER(ctypes.c_double)), ("hook", _HOOK), ("real_time", ctypes.c_double),
                ("stop", ctypes.POINTER(ctypes.c_int))]


class _Outcome(ctypes.Structure):
    _fields_ = [("steps_done", ctypes.c_long), ("instance", ctypes.c_int), ("time", ctypes.c_double),
                ("status", ctypes.c_int), ("n_warnings", ctypes.c_int), ("function", ctypes.c_char * 24),
                ("store_index", ctypes.c_int), ("worst_lag", ctypes.c_double), ("overruns", ctypes.c_long),
                ("wall", ctypes.c_double)]


_LIB: ctypes.CDLL | None = None


def load_library() -> ctypes.CDLL:
    """The compiled loop (compiled first if needed); checks that its structs match these."""
    global _LIB  # one handle per process, like any loaded shared library
    if _LIB is None:
        lib = ctypes.CDLL(str(library_path()))
        lib.fastloop_run.argtypes = [ctypes.POINTER(_Plan), ctypes.c_void_p, ctypes.POINTER(_Outcome),
                                     ctypes.c_char_p, ctypes.c_size_t]
        lib.fastloop_run.restype = ctypes.c_int
        for name in ("fastloop_sizeof_plan", "fastloop_sizeof_outcome"):
            getattr(lib, name).restype = ctypes.c_size_t
        if (lib.fastloop_sizeof_plan() != ctypes.sizeof(_Plan)
                or lib.fastloop_sizeof_outcome() != ctypes.sizeof(_Outcome)):
            raise FastLoopBuildError("fastloop: the C structs and the ctypes mirrors in __init__.py differ")
        _LIB = lib
    return _LIB


def _output_array(out: np.ndarray | None, n_steps: int, width: int) -> np.ndarray:
    shape = (int(n_steps) + 1, width)
    if out is None:
        return np.zeros(shape, dtype=np.float64)
    if out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError(f"run_plan: out must be a writeable C-contiguous float64 array of shape {shape}, "
                         f"got {out.dtype} {out.shape}")
    return out


def _kinds_used(conns, rec) -> tuple[dict[int, set[int]], dict[int, set[int]]]:
    """slave index -> kind codes it is fetched in, and pushed in."""
    gets: dict[int, set[int]] = {}
    sets: dict[int, set[int]] = {}
    for src, _svr, dst, _dvr, sk, dk in conns:
        gets.setdefault(src, set()).add(sk)
        sets.setdefault(dst, set()).add(dk)
    for inst, _vr, kind in rec:
        gets.setdefault(inst, set()).add(kind)
    return gets, sets


def _fill_instance(entry: _Instance, slave, i: int, gets: set[int], sets: set[int]) -> None:
    """The component and function addresses of one slave (FMI 3.0 if it is an fmpy FMU3Slave): the
    get/set functions of the kinds it is exchanged in only (an FMU need not export the others)."""
    version = int(type(slave).__name__[3]) if type(slave).__name__[:3] == "FMU" else 2
    entry.component = slave.component
    entry.fmi_version = version
    entry.do_step = function_address(slave, f"fmi{version}DoStep")
    if version == 2:
        try:
            entry.get_boolean_status = function_address(slave, "fmi2GetBooleanStatus")
        except (ValueError, AttributeError):
            entry.get_boolean_status = None
    for direction, used in (("Get", gets), ("Set", sets)):
        for k in used:
            if version < 3 and k >= len(_FMI2_KINDS):
                raise ValueError(f"run_plan: slave {i} is an FMI {version}.0 FMU; kind {KINDS[k]} is FMI 3.0 only")
            name = (f"fmi{version}{direction}{_FMI2_KINDS[k]}" if version < 3
                    else f"fmi3{direction}{FMI3_KINDS[KINDS[k]][1]}")
            getattr(entry, direction.lower())[k] = function_address(slave, name)


def run_plan(slaves: Sequence, connections, order, *, algorithm: str = "gauss-seidel", start_time: float,
             step: float, n_steps: int, record, out: np.ndarray | None = None,
             check_nonfinite: bool = False, table=(), table_values: np.ndarray | None = None,
             hook=None, real_time: float = 0.0, stop: ctypes.c_int | None = None) -> LoopResult:
    """Step initialized fmpy FMU2Slave / FMU3Slave objects; see the module docstring for the full contract."""
    conns, order, alg, rec = check_arguments(len(slaves), connections, order, algorithm, step, n_steps, record)
    *_, tab = check_arguments(len(slaves), [], order, algorithm, step, n_steps, table)
    values = _output_array(out, n_steps, len(rec))
    instances = (_Instance * len(slaves))()
    gets, sets = _kinds_used(conns, rec)
    for inst, _vr, kind in tab:
        sets.setdefault(inst, set()).add(kind)
    if tab:
        table_values = np.ascontiguousarray(table_values, dtype=np.float64)
        if table_values.shape != (int(n_steps), len(tab)):
            raise ValueError(f"run_plan: table_values must have the shape {(int(n_steps), len(tab))}, "
                             f"got {table_values.shape}")
    for i, slave in enumerate(slaves):
        if not slave.component:
            raise ValueError(f"run_plan: slave {i} has no component (not instantiated, or freed)")
        _fill_instance(instances[i], slave, i, gets.get(i, set()), sets.get(i, set()))
    c_conns = (_Connection * max(1, len(conns)))(*[_Connection(*c) for c in conns])
    c_order = (ctypes.c_int * len(order))(*order)
    c_rec = (_Variable * max(1, len(rec)))(*[_Variable(*r) for r in rec])
    c_tab = (_Variable * max(1, len(tab)))(*[_Variable(*r) for r in tab])
    c_tab_values = table_values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) if tab else None
    plan = _Plan(len(slaves), instances, len(conns), c_conns, len(order), c_order, alg, float(start_time),
                 float(step), int(n_steps), len(rec), c_rec, int(bool(check_nonfinite)), len(tab), c_tab, c_tab_values,
                 _HOOK(hook) if hook is not None else _HOOK(), float(real_time or 0.0),
                 ctypes.pointer(stop) if stop is not None else None)
    outcome = _Outcome()
    errbuf = ctypes.create_string_buffer(512)
    rc = load_library().fastloop_run(ctypes.byref(plan), values.ctypes.data, ctypes.byref(outcome), errbuf,
                                     len(errbuf))
    if rc < 0:
        raise ValueError(errbuf.value.decode(errors="replace") or f"fastloop_run returned {rc}")
    if rc == 1:
        done = int(outcome.steps_done)
        raise LoopError(outcome.instance, outcome.time, outcome.function.decode(), outcome.status, done,
                        _time_axis(start_time, step, done), values[: done + 1].copy(), outcome.n_warnings)
    if rc in (2, 3, 4):
        done = int(outcome.steps_done)
        return LoopResult(time=_time_axis(start_time, step, done), values=values[: done + 1],
                          n_warnings=int(outcome.n_warnings),
                          status={2: "terminated", 3: "nonfinite", 4: "interrupted"}[rc],
                          instance=int(outcome.instance), at_time=float(outcome.time),
                          store_index=int(outcome.store_index))
    pacing = None
    if real_time:
        pacing = {"factor": float(real_time), "achieved": n_steps * step / outcome.wall if outcome.wall > 0 else 0.0,
                  "worst_lag_s": float(outcome.worst_lag), "overruns": int(outcome.overruns), "steps": int(n_steps)}
    return LoopResult(time=_time_axis(start_time, step, n_steps), values=values, n_warnings=int(outcome.n_warnings),
                      pacing=pacing)


def _time_axis(start_time: float, step: float, n_steps: int) -> np.ndarray:
    """t_k = start_time + k * step, the same double the steppers pass to fmi2DoStep."""
    return start_time + np.arange(n_steps + 1, dtype=np.float64) * step
