"""The compiled stepper (backend "c") over fmpy-loaded FMI 1.0, 2.0 and 3.0 co-simulation slaves.

fmpy still extracts, loads, instantiates and initializes the FMUs; run_plan then steps them in C,
calling each FMU's fmi2DoStep / fmi2Get* / fmi2Set* (fmi1..., fmi3DoStep / fmi3GetFloat64 ...) through
function pointers taken from the slave's shared library, and records into a numpy array. Its pure-Python twin is the master's
Python backend (vsj_cosim.master.step_python over vsj_cosim.master.layout): the same plan
(vsj_cosim.master.plan.compile_plan: Python builds it, the C loop only executes its tables), the same calls in
the same order, the same result bit for bit (tests/master/test_master_engine.py). The master itself calls
run_compiled_plan(slaves, plan, order, LoopOptions(...)) with the plan of its layout.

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
        algorithm="gauss-seidel",  # or any of vsj_cosim.master.algorithms.names()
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
from ...fmi.types import FMI3_KINDS, KINDS, STEPPED
from ..algorithms import names as algorithm_names
from ..plan import TYPE_NAMES, CompiledPlan, LoopError, check_arguments, compile_plan, scenario_tables

__all__ = ["run_plan", "run_compiled_plan", "LoopOptions", "LoopResult", "LoopError", "NotConverged", "FastLoopBuildError",
           "load_library", "scenario_tables", "TYPE_NAMES", "algorithm_names"]

N_KINDS = len(KINDS)
N_STORES = len(STEPPED)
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
    adaptive: dict | None = None  # LoopOptions.adaptive: master.adaptive.AdaptiveStats.report()'s keys


@dataclass
class LoopOptions:
    """How the compiled loop steps a plan (see the module docstring)."""
    start_time: float
    step: float
    n_steps: int
    out: np.ndarray | None = None            # preallocated (n_steps + 1, columns) float64 record, or None
    check_nonfinite: bool = False            # a NaN/Inf fetched ends the run (status "nonfinite")
    table_values: np.ndarray | None = None   # (n_steps, input-table columns) values set before each step
    hook: object = None                      # hook(phase, position, row) -> 0: the caller's String exchange
    real_time: float = 0.0                   # > 0: pace against the wall clock
    stop: ctypes.c_int | None = None         # set non-zero (any thread) to end after the current step
    # [experiment.iterate]: (tolerance, max_iterations, [(store code, store index) of each loop slot]) or None
    iterate: tuple[float, int, list[tuple[int, int]]] | None = None
    # [experiment.adaptive]: (tolerance, min_step, max_step, [Real store index of each coupling value]) or None
    adaptive: tuple[float, float, float, list[int]] | None = None


class NotConverged(Exception):
    """An iterated step did not converge (LoopOptions.iterate): at `time`, the last pass's largest relative change
    `change` of a loop slot in store `store`; rows 0..steps_done are in `values`."""

    def __init__(self, time: float, change: float, store: int, steps_done: int, values: np.ndarray, n_warnings: int):
        super().__init__(f"not converged at t = {time!r} s")
        self.time, self.change, self.store, self.steps_done, self.values = time, change, store, steps_done, values
        self.n_warnings = n_warnings


# The ctypes mirrors of fastloop.h's structs (load_library checks their sizes against the C ones).
class _Instance(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("fmi_version", ctypes.c_int), ("do_step", ctypes.c_void_p),
                ("get_boolean_status", ctypes.c_void_p), ("get", ctypes.c_void_p * N_KINDS),
                ("set", ctypes.c_void_p * N_KINDS), ("get_state", ctypes.c_void_p), ("set_state", ctypes.c_void_p),
                ("free_state", ctypes.c_void_p)]


class _Batch(ctypes.Structure):
    _fields_ = [("inst", ctypes.c_int), ("kind", ctypes.c_int), ("store", ctypes.c_int), ("n", ctypes.c_int),
                ("offset", ctypes.c_int), ("vr", ctypes.POINTER(ctypes.c_uint)), ("src", ctypes.POINTER(ctypes.c_int))]


class _Op(ctypes.Structure):
    _fields_ = [("code", ctypes.c_int), ("position", ctypes.c_int), ("every", ctypes.c_int), ("phase", ctypes.c_int)]


_HOOK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_long)
_INTS = ctypes.POINTER(ctypes.c_int)


class _Plan(ctypes.Structure):
    _fields_ = [("n_instances", ctypes.c_int), ("instances", ctypes.POINTER(_Instance)),
                ("n_positions", ctypes.c_int), ("order", _INTS),
                ("fetch_start", _INTS), ("fetch", ctypes.POINTER(_Batch)),
                ("push_start", _INTS), ("push", ctypes.POINTER(_Batch)),
                ("store_size", ctypes.c_int * N_STORES), ("n_ops", ctypes.c_int), ("ops", ctypes.POINTER(_Op)),
                ("start_time", ctypes.c_double), ("step", ctypes.c_double), ("n_steps", ctypes.c_long),
                ("n_record", ctypes.c_int), ("column_store", _INTS), ("column_index", _INTS),
                ("check_nonfinite", ctypes.c_int), ("n_table", ctypes.c_int), ("table_store", _INTS),
                ("table_slot", _INTS), ("table_values", ctypes.POINTER(ctypes.c_double)), ("hook", _HOOK),
                ("real_time", ctypes.c_double), ("stop", _INTS), ("max_iterations", ctypes.c_int),
                ("iterate_tolerance", ctypes.c_double), ("n_loop", ctypes.c_int), ("loop_store", _INTS),
                ("loop_index", _INTS), ("adaptive", ctypes.c_int), ("adaptive_tolerance", ctypes.c_double),
                ("adaptive_min_step", ctypes.c_double), ("adaptive_max_step", ctypes.c_double),
                ("n_coupling", ctypes.c_int), ("coupling_index", _INTS)]


class _Outcome(ctypes.Structure):
    _fields_ = [("steps_done", ctypes.c_long), ("instance", ctypes.c_int), ("time", ctypes.c_double),
                ("status", ctypes.c_int), ("n_warnings", ctypes.c_int), ("function", ctypes.c_char * 24),
                ("store_index", ctypes.c_int), ("worst_lag", ctypes.c_double), ("overruns", ctypes.c_long),
                ("wall", ctypes.c_double), ("change", ctypes.c_double), ("accepted", ctypes.c_long),
                ("rejected", ctypes.c_long), ("do_steps", ctypes.c_long), ("error_squares", ctypes.c_double),
                ("error_bound", ctypes.c_double), ("smallest_step", ctypes.c_double),
                ("largest_step", ctypes.c_double)]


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


def _kinds_used(plan: CompiledPlan, order: Sequence[int]) -> tuple[dict[int, set[int]], dict[int, set[int]]]:
    """slave index -> kind codes it is fetched in, and pushed in (the plan's batches)."""
    gets: dict[int, set[int]] = {i: set() for i in order}
    sets: dict[int, set[int]] = {i: set() for i in order}
    for batches in plan.fetch:
        for b in batches:
            gets[b.inst].add(b.kind)
    for batches in plan.push:
        for b in batches:
            sets[b.inst].add(b.kind)
    return gets, sets


def _fill_instance(entry: _Instance, slave, i: int, gets: set[int], sets: set[int], states: bool = False) -> None:
    """The component and function addresses of one slave (FMI 3.0 if it is an fmpy FMU3Slave): the
    get/set functions of the kinds it is exchanged in only (an FMU need not export the others)."""
    version = int(type(slave).__name__[3]) if type(slave).__name__[:3] == "FMU" else 2
    entry.component = slave.component
    entry.fmi_version = version
    entry.do_step = function_address(slave, f"fmi{version}DoStep")
    if states:  # an iterated plan saves and restores every instance's state
        word = "State" if version == 3 else "state"
        entry.get_state, entry.set_state, entry.free_state = (
            function_address(slave, f"fmi{version}{what}FMU{word}") for what in ("Get", "Set", "Free"))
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
    """Step initialized fmpy FMU2Slave / FMU3Slave objects; see the module docstring for the full contract.
    The plan is built here (plan.compile_plan) and stepped by run_compiled_plan."""
    conns, order, algorithm, rec = check_arguments(len(slaves), connections, order, algorithm, step, n_steps, record)
    *_, tab = check_arguments(len(slaves), [], order, algorithm, step, n_steps, table)
    plan = compile_plan(conns, order, rec, tab, algorithm)
    return run_compiled_plan(slaves, plan, order, LoopOptions(
        start_time=start_time, step=step, n_steps=n_steps, out=out, check_nonfinite=check_nonfinite,
        table_values=table_values, hook=hook, real_time=real_time, stop=stop))


def _ints(values: Sequence[int]):
    return (ctypes.c_int * max(1, len(values)))(*values)


def _batches(per_position: list, with_src: bool, keep: list) -> tuple:
    """The plan's batches of every position as one C array and the start index of each position's."""
    flat = [b for batches in per_position for b in batches]
    starts = [0]
    for batches in per_position:
        starts.append(starts[-1] + len(batches))
    array = (_Batch * max(1, len(flat)))()
    for entry, b in zip(array, flat):
        vr = (ctypes.c_uint * len(b.vrs))(*b.vrs)
        src = _ints(b.src) if with_src else None
        keep.extend((vr, src))
        entry.inst, entry.kind, entry.store, entry.n, entry.offset = b.inst, b.kind, b.type, len(b.vrs), b.offset
        entry.vr = vr
        entry.src = src
    return array, _ints(starts)


def run_compiled_plan(slaves: Sequence, plan: CompiledPlan, order: Sequence[int], options: LoopOptions) -> LoopResult:
    """Step the plan (built by plan.compile_plan for these slaves, in `order`: slave index per position) in C."""
    n_steps = int(options.n_steps)
    values = _output_array(options.out, n_steps, len(plan.columns))
    n_table = len(plan.table_slots)
    table_values = options.table_values
    if n_table:
        table_values = np.ascontiguousarray(table_values, dtype=np.float64)
        if table_values.shape != (n_steps, n_table):
            raise ValueError(f"run_plan: table_values must have the shape {(n_steps, n_table)}, "
                             f"got {table_values.shape}")
    instances = (_Instance * len(slaves))()
    gets, sets = _kinds_used(plan, order)
    for i, slave in enumerate(slaves):
        if not slave.component:
            raise ValueError(f"run_plan: slave {i} has no component (not instantiated, or freed)")
        _fill_instance(instances[i], slave, i, gets.get(i, set()), sets.get(i, set()),
                       options.iterate is not None or options.adaptive is not None)
    keep: list = []  # the ctypes arrays the batches point into, alive while the loop runs
    fetch, fetch_start = _batches(plan.fetch, False, keep)
    push, push_start = _batches(plan.push, True, keep)
    ops = (_Op * max(1, len(plan.ops)))(*[_Op(*op) for op in plan.ops])
    c_plan = _Plan(
        n_instances=len(slaves), instances=instances, n_positions=len(order), order=_ints(list(order)),
        fetch_start=fetch_start, fetch=fetch, push_start=push_start, push=push,
        store_size=(ctypes.c_int * N_STORES)(*plan.sizes), n_ops=len(plan.ops), ops=ops,
        start_time=float(options.start_time), step=float(options.step), n_steps=n_steps,
        n_record=len(plan.columns), column_store=_ints([s for s, _i in plan.columns]),
        column_index=_ints([i for _s, i in plan.columns]), check_nonfinite=int(bool(options.check_nonfinite)),
        n_table=n_table, table_store=_ints([s for s, _i in plan.table_slots]),
        table_slot=_ints([i for _s, i in plan.table_slots]),
        table_values=table_values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) if n_table else None,
        hook=_HOOK(options.hook) if options.hook is not None else _HOOK(), real_time=float(options.real_time or 0.0),
        stop=ctypes.pointer(options.stop) if options.stop is not None else None)
    if options.iterate is not None:
        tolerance, max_iterations, slots = options.iterate
        c_plan.max_iterations, c_plan.iterate_tolerance, c_plan.n_loop = int(max_iterations), float(tolerance), len(slots)
        c_plan.loop_store, c_plan.loop_index = _ints([s for s, _i in slots]), _ints([i for _s, i in slots])
    if options.adaptive is not None:
        tolerance, min_step, max_step, coupling = options.adaptive
        c_plan.adaptive, c_plan.adaptive_tolerance = 1, float(tolerance)
        c_plan.adaptive_min_step, c_plan.adaptive_max_step = float(min_step), float(max_step)
        c_plan.n_coupling, c_plan.coupling_index = len(coupling), _ints([int(i) for i in coupling])
    outcome = _Outcome()
    errbuf = ctypes.create_string_buffer(512)
    rc = load_library().fastloop_run(ctypes.byref(c_plan), values.ctypes.data, ctypes.byref(outcome), errbuf,
                                     len(errbuf))
    start_time, step = options.start_time, options.step
    if rc < 0:
        raise ValueError(errbuf.value.decode(errors="replace") or f"fastloop_run returned {rc}")
    if rc == 1:
        done = int(outcome.steps_done)
        raise LoopError(outcome.instance, outcome.time, outcome.function.decode(), outcome.status, done,
                        _time_axis(start_time, step, done), values[: done + 1].copy(), outcome.n_warnings)
    if rc == 5:
        done = int(outcome.steps_done)
        raise NotConverged(float(outcome.time), float(outcome.change), int(outcome.store_index), done,
                           values[: done + 1].copy(), int(outcome.n_warnings))
    adaptive = None
    if options.adaptive is not None:
        adaptive = {"accepted": int(outcome.accepted), "rejected": int(outcome.rejected),
                    "do_steps": int(outcome.do_steps), "error_estimate": float(outcome.error_squares) ** 0.5,
                    "error_bound": float(outcome.error_bound), "smallest_step": float(outcome.smallest_step),
                    "largest_step": float(outcome.largest_step)}
    if rc in (2, 3, 4):
        done = int(outcome.steps_done)
        return LoopResult(time=_time_axis(start_time, step, done), values=values[: done + 1],
                          n_warnings=int(outcome.n_warnings),
                          status={2: "terminated", 3: "nonfinite", 4: "interrupted"}[rc],
                          instance=int(outcome.instance), at_time=float(outcome.time),
                          store_index=int(outcome.store_index), adaptive=adaptive)
    pacing = None
    if options.real_time:
        pacing = {"factor": float(options.real_time),
                  "achieved": n_steps * step / outcome.wall if outcome.wall > 0 else 0.0,
                  "worst_lag_s": float(outcome.worst_lag), "overruns": int(outcome.overruns), "steps": n_steps}
    return LoopResult(time=_time_axis(start_time, step, n_steps), values=values, n_warnings=int(outcome.n_warnings),
                      pacing=pacing, adaptive=adaptive)


def _time_axis(start_time: float, step: float, n_steps: int) -> np.ndarray:
    """t_k = start_time + k * step, the same double the steppers pass to fmi2DoStep."""
    return start_time + np.arange(n_steps + 1, dtype=np.float64) * step
