"""The co-simulation master: runs any FMI 2.0 co-simulation FMUs wired by a Scenario.

Sampling convention (as fmpy.simulate_fmu): one row at start_time, right after initialization, then one
row after every communication step, so a run has n_steps + 1 rows at t_k = start_time + k * step.
Recorded inputs hold the value the FMU was given for the step that just ended.

Algorithms:
- gauss-seidel (default): instances step one after another in an order taken from the connection graph
  (topological; a cycle is broken at the instance declared first in the scenario); each instance's inputs
  are set from the newest outputs, i.e. those its upstream instances produced in this same step.
- jacobi: every instance steps on the outputs of the previous communication point.

Engines (the stepping loop only; fmpy reads, extracts, loads, instantiates and the master initializes
in both):
- "c" (default): vsj_cosim.fastloop's compiled loop calls the FMUs' fmi2 functions directly.
- "python": the loop below, ctypes calls on prebuilt arrays plus one numpy take (with out=) per connected
  instance and type; for debugging. Both make the same fmi2 calls in the same order, with the same
  arguments, so their records are identical bit for bit (tests/test_master_engine.py).

Setup: model descriptions come from vsj_cosim.fmus' per-process cache and each FMU is extracted once
into a persistent cache keyed by the file's content hash (vsj_cosim.fmus.unzipped), so a run does not
unzip or delete anything; each FMU library stays loaded, with its function signatures, for the
process (FMU2SlaveCached). docs/performance.md, "Setup", has the figures.
"""
from __future__ import annotations

import ctypes
import sys
import threading
import time as _time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import fmpy
import numpy as np
from fmpy import fmi1, fmi2

from . import fmus
from .errors import SimulationError
from .scenario import Scenario

# FMI base type -> (ctypes element, numpy dtype, fmpy get/set function names). Enumeration is an Integer.
TYPES = {
    "Real": (ctypes.c_double, np.float64, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (ctypes.c_int, np.int32, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (ctypes.c_int, np.int32, "fmi2GetBoolean", "fmi2SetBoolean"),
}
BASE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}
MAX_PRINTED_WARNINGS = 10
STATUS_CATEGORIES = ("logStatusWarning", "logStatusError", "logStatusDiscard", "logStatusFatal")
ENGINES = ("c", "python")
PROGRESS_INTERVAL = 0.1  # s between progress reports while the compiled loop runs


@dataclass
class Result:
    """Recorded values: time (n,) and values["inst.var"] (n,), with units["inst.var"] ("" if none)."""
    time: np.ndarray
    values: dict[str, np.ndarray]
    units: dict[str, str]
    algorithm: str = "gauss-seidel"
    order: list[str] = field(default_factory=list)
    order_reason: str = ""
    complete: bool = True
    error: str = ""
    warnings: int = 0
    wall_time: float = 0.0
    steps: int = 0
    loop_time: float = 0.0      # wall time of the stepping loop alone (s)
    engine: str = "c"           # the stepping loop that ran: "c" (compiled) or "python"


def plan_order(scenario: Scenario) -> tuple[list[str], str]:
    """Gauss-Seidel order: explicit experiment.order, else topological over the connections."""
    names = list(scenario.instances)
    if scenario.order:
        return list(scenario.order), "as given by experiment.order"
    upstream = {n: {c.src_instance for c in scenario.connections if c.dst_instance == n and c.src_instance != n}
                for n in names}
    order: list[str] = []
    broken: list[str] = []
    remaining = list(names)
    while remaining:
        ready = [n for n in remaining if not (upstream[n] - set(order))]
        if not ready:  # a feedback loop: step the first-declared remaining instance on older inputs
            ready = [remaining[0]]
            broken.append(remaining[0])
        order.append(ready[0])
        remaining.remove(ready[0])
    reason = "from the connection graph"
    if broken:
        reason += "; feedback loop broken at " + ", ".join(broken) + " (declared first: it steps on the previous " \
                  "outputs of its upstream instances)"
    return order, reason


class _Logger:
    """Collects each instance's log messages; prints warnings (a few, then a count)."""

    def __init__(self, log: Callable[[str], None]):
        self.log = log
        self.messages: dict[str, deque] = {}
        self.warnings: dict[str, int] = {}

    def _on_message(self, _env, name, status, category, message):
        inst = name.decode(errors="replace") if name else "?"
        text = message.decode(errors="replace") if message else ""
        cat = category.decode(errors="replace") if category else ""
        self.messages.setdefault(inst, deque(maxlen=20)).append((status, cat, text))
        if status == fmi2.fmi2Warning:
            self.warn(inst, f"[{cat}] {text}" if cat else text)

    def warn(self, inst: str, text: str) -> None:
        n = self.warnings.get(inst, 0) + 1
        self.warnings[inst] = n
        if n <= MAX_PRINTED_WARNINGS:
            self.log(f"warning: {inst}: {text}")
        elif n == MAX_PRINTED_WARNINGS + 1:
            self.log(f"warning: {inst}: further warnings are counted, not printed")

    def report(self, inst: str) -> list[str]:
        msgs = list(self.messages.get(inst, ()))
        bad = [m for m in msgs if m[0] >= fmi2.fmi2Warning] or msgs
        labels = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
        return [f"[{labels[min(s, 5)]}] {text}" for s, _c, text in bad[-5:]]


class _Runtime:
    """One loaded instance with its prebuilt buffers."""

    def __init__(self, name: str, slave: fmi2.FMU2Slave):
        self.name = name
        self.slave = slave
        self.c = slave.component
        self.do_step = slave._functions["fmi2DoStep"]
        self.setters: list[tuple] = []   # (fn, c, vr, n, buf, store, idx, view)
        self.getters: list[tuple] = []   # (fn, c, vr, n, buf)


def _fail(logger: _Logger, inst: str, function: str, t: float, status: int) -> SimulationError:
    return SimulationError(inst, function, t, status, logger.report(inst))


@dataclass
class _Layout:
    """Where every fetched value lives: one shared store per type, each instance's values contiguous."""
    fetch: dict[str, dict[str, list[str]]]        # instance -> type -> variables fetched after each step
    offsets: dict[str, dict[str, int]]            # type -> instance -> first index in the store
    column: dict[str, tuple[str, int]]            # "inst.var" -> (type, index in the store)
    store: dict[str, ctypes.Array]
    store_np: dict[str, np.ndarray]
    records: dict[str, np.ndarray]                # type -> (n_steps + 1, store size)
    active_types: list[str]


def _layout(scenario: Scenario, order: list[str]) -> _Layout:
    var = scenario.variables
    fetch: dict[str, dict[str, list[str]]] = {n: {t: [] for t in TYPES} for n in scenario.instances}
    refs = [(c.src_instance, c.src_variable) for c in scenario.connections] + \
        [tuple(r.split(".", 1)) for r in scenario.record]
    for inst, v in refs:  # connection sources and recorded variables
        if var[inst][v].type not in BASE:
            raise ValueError(f"{inst}.{v}: {var[inst][v].type} variables cannot be recorded or connected")
        lst = fetch[inst][BASE[var[inst][v].type]]
        if v not in lst:
            lst.append(v)
    offsets: dict[str, dict[str, int]] = {t: {} for t in TYPES}
    column: dict[str, tuple[str, int]] = {}
    size = {t: 0 for t in TYPES}
    for inst in order:
        for t in TYPES:
            offsets[t][inst] = size[t]
            for v in fetch[inst][t]:
                column[f"{inst}.{v}"] = (t, size[t])
                size[t] += 1
    store = {t: (TYPES[t][0] * max(size[t], 1))() for t in TYPES}
    return _Layout(fetch, offsets, column, store, {t: np.ctypeslib.as_array(store[t]) for t in TYPES},
                   {t: np.zeros((scenario.n_steps + 1, size[t]), dtype=TYPES[t][1]) for t in TYPES},
                   [t for t in TYPES if size[t]])


# fmpy's native logger proxy keeps ONE process-wide pointer to the last Python logger registered.
# A per-run ctypes callback would be freed after the run and the next FMU that logs anywhere in the
# process would call freed memory, so a single callback lives as long as the process and forwards
# to the run that is active.
_ACTIVE_LOGGER: list[_Logger | None] = [None]


def _dispatch(env, name, status, category, message) -> None:
    logger = _ACTIVE_LOGGER[0]
    if logger is not None:
        logger._on_message(env, name, status, category, message)


_LOGGER_CALLBACK = fmi2.fmi2CallbackLoggerTYPE(_dispatch)


def _callbacks(logger: _Logger) -> fmi2.fmi2CallbackFunctions:
    _ACTIVE_LOGGER[0] = logger
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = _LOGGER_CALLBACK
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    try:  # fmpy's native proxy formats printf-style messages before they reach Python
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(callbacks))
    except Exception:  # pragma: no cover - platform without the proxy library
        pass
    return callbacks


class _Library:
    """One FMU shared library, held open for the life of the process, and its fmi2 functions with
    fmpy's ctypes signatures, looked up on first use (a run calls about a dozen of the ~35).

    Holding the library open means a run does not unload and reload it (dlclose/dlopen and symbol
    lookups, about 0.1 ms per instance): the instances' own dlopen/dlclose only count references.
    Static data in a library (FMI 2.0 FMUs keep their state in the instance) therefore lives on from
    one run to the next in the same process, as it already did between the instances of one run."""

    def __init__(self, path: str, signatures: dict[str, tuple]):
        self.dll = ctypes.CDLL(path)
        self.functions = _LazyFunctions(self.dll, signatures)


class _LazyFunctions(dict):
    def __init__(self, dll, signatures: dict[str, tuple]):
        super().__init__()
        self.dll, self.signatures = dll, signatures

    def __missing__(self, name: str):
        argnames, argtypes, restype = self.signatures[name]  # KeyError for a name fmpy does not know
        c_fun = getattr(self.dll, name)
        c_fun.argnames, c_fun.argtypes, c_fun.restype = argnames, argtypes, restype
        self[name] = c_fun
        return c_fun


_LIBRARIES: dict[str, _Library] = {}


class FMU2SlaveCached(fmi2.FMU2Slave):
    """fmpy's FMU2Slave, with the ctypes signatures of its fmi2 functions worked out once per process
    and its library's functions shared by every instance of that library (see _Library).

    fmpy derives the signatures for every new slave from the Python signatures of its ~35 fmi2*
    methods (inspect.getmembers + inspect.signature) and looks every function up in the library,
    about 1 ms per instance. The first slave of the process does exactly that; later ones reuse the
    (argnames, argtypes, restype) it found, which is all fmpy's derivation produces. (A library
    lacking an fmi2 function therefore fails when that function is first called, not at load; the
    class name must start with "FMU2": fmpy picks the function prefix from it.)"""

    _signatures: dict[str, tuple] | None = None

    def _loadFunctions(self) -> None:
        cls = type(self)
        if cls._signatures is None:
            super()._loadFunctions()
            cls._signatures = {name: (f.argnames, f.argtypes, f.restype) for name, f in self._functions.items()}
        path = self.dll._name
        lib = _LIBRARIES.get(path)
        if lib is None:
            lib = _LIBRARIES[path] = _Library(path, cls._signatures)
        # Same loaded object, same handle: freeLibrary's dlclose still drops this instance's reference.
        self.dll = lib.dll
        self._functions = lib.functions


def _instantiate(scenario: Scenario, inst: str, callbacks, logger: _Logger) -> _Runtime:
    """Instantiate (from the cached extraction), switch on the status log categories, set up, set parameters."""
    spec = scenario.instances[inst]
    t0 = scenario.start_time
    md = fmus.model_description(spec.fmu)
    slave = FMU2SlaveCached(guid=md.guid, unzipDirectory=str(fmus.unzipped(spec.fmu)),
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst)
    categories = list(spec.logging) or [c.name for c in md.logCategories if c.name in STATUS_CATEGORIES]
    try:
        # loggingOn=False, then only the wanted categories: some FMUs switch on every category (even
        # per-call logging) with loggingOn, which would cost a Python callback per FMI call.
        slave.instantiate(callbacks=callbacks, loggingOn=False)
    except Exception:
        raise _fail(logger, inst, "fmi2Instantiate", t0, fmi2.fmi2Error) from None
    rt = _Runtime(inst, slave)
    if categories:
        _call(logger, inst, t0, "fmi2SetDebugLogging", slave.setDebugLogging, True, categories)
    _call(logger, inst, t0, "fmi2SetupExperiment", slave.setupExperiment, scenario.tolerance, t0, scenario.stop_time)
    _set_parameters(logger, rt, spec.parameters, scenario.variables[inst], t0)
    return rt


def _prebuild(rt: _Runtime, scenario: Scenario, lay: _Layout) -> None:
    """The per-step calls of one instance, with their value-reference and value arrays."""
    var = scenario.variables[rt.name]
    for t in lay.active_types:
        ctype, _dtype, get_name, set_name = TYPES[t]
        names = lay.fetch[rt.name][t]
        if names:
            vr = (ctypes.c_uint * len(names))(*[var[v].vr for v in names])
            buf = (ctype * len(names)).from_buffer(lay.store[t], lay.offsets[t][rt.name] * ctypes.sizeof(ctype))
            rt.getters.append((rt.slave._functions[get_name], rt.c, vr, len(names), buf))
        ins = [c for c in scenario.connections if c.dst_instance == rt.name and BASE[var[c.dst_variable].type] == t]
        if ins:
            vr = (ctypes.c_uint * len(ins))(*[var[c.dst_variable].vr for c in ins])
            buf = (ctype * len(ins))()
            idx = np.array([lay.column[c.src][1] for c in ins], dtype=np.intp)
            rt.setters.append((rt.slave._functions[set_name], rt.c, vr, len(ins), buf, lay.store_np[t], idx,
                               np.ctypeslib.as_array(buf)))


def _initialize(seq: list[_Runtime], logger: _Logger, t0: float) -> None:
    """Enter initialization, fetch every source value, pass outputs to inputs (once per instance, so chains
    settle), exit, and fetch the values of t0."""
    for rt in seq:
        _call(logger, rt.name, t0, "fmi2EnterInitializationMode", rt.slave.enterInitializationMode)
    for rt in seq:  # every source value first, so no input is set from an empty store
        _fetch(logger, rt, t0)
    for _ in range(len(seq)):
        for rt in seq:
            _exchange(logger, rt, t0)
    for rt in seq:
        _call(logger, rt.name, t0, "fmi2ExitInitializationMode", rt.slave.exitInitializationMode)
    for rt in seq:
        _exchange(logger, rt, t0)


def run_scenario(scenario: Scenario, progress: Callable[[float], None] | None = None,
                 log: Callable[[str], None] | None = None, engine: str = "c") -> Result:
    """Run one scenario (no sweep). Raises SimulationError, whose .partial holds the rows recorded so far.

    engine: "c" steps in the compiled loop (falls back to "python", with a one-line notice through
    `log`, if it cannot be compiled), "python" in the pure-Python loop. progress(fraction) is called
    during the run and with 1.0 at its end (from a helper thread while the compiled loop runs)."""
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r} must be one of {', '.join(ENGINES)}")
    log = log or (lambda msg: print(msg, file=sys.stderr))
    if engine == "c" and not compiled_loop_available(log):
        engine = "python"
    order, reason = plan_order(scenario)
    n_steps, t0, h = scenario.n_steps, scenario.start_time, scenario.step
    logger = _Logger(log)
    callbacks = _callbacks(logger)
    lay = _layout(scenario, order)
    runtimes: list[_Runtime] = []
    k_done = -1
    started = _time.perf_counter()

    def result(error: str) -> Result:
        res = _result(scenario, lay, k_done, order, reason, logger, started, error)
        res.engine = engine
        return res

    try:
        for inst in order:
            runtimes.append(_instantiate(scenario, inst, callbacks, logger))
        for rt in runtimes:
            _prebuild(rt, scenario, lay)
        _initialize(runtimes, logger, t0)
        for t in lay.active_types:
            lay.records[t][0] = lay.store_np[t]
        k_done = 0
        loop_start = _time.perf_counter()
        try:
            if engine == "c":
                k_done = _run_compiled(scenario, order, runtimes, lay, progress, logger)
            else:
                loop = _loop_jacobi if scenario.algorithm == "jacobi" else _loop_gauss_seidel
                k_done = loop(runtimes, lay.records, lay.store_np, lay.active_types, n_steps, t0, h, progress,
                              max(1, n_steps // 100), logger)
        except _StepFailure as f:
            k_done = f.k - 1
            raise _fail(logger, f.inst, f.function, f.time, f.status) from None
        loop_time = _time.perf_counter() - loop_start
        for rt in runtimes:
            st = rt.slave._functions["fmi2Terminate"](rt.c)
            if st > fmi2.fmi2Warning:
                raise _fail(logger, rt.name, "fmi2Terminate", scenario.stop_time, st)
        if progress is not None:
            progress(1.0)
        res = result("")
        res.loop_time = loop_time
        return res
    except SimulationError as exc:
        exc.partial = result(str(exc)) if k_done >= 0 else None
        raise
    finally:
        for rt in runtimes:
            try:
                rt.slave._functions["fmi2FreeInstance"](rt.c)
                rt.slave.freeLibrary()
            except Exception:
                pass
        _ACTIVE_LOGGER[0] = None


_COMPILED: list[str | None] = []  # [] = not tried yet; [None] = available; [reason] = not available


def compiled_loop_available(log: Callable[[str], None] | None = None) -> bool:
    """Whether the compiled loop can be loaded (compiling it on first use); says once why not."""
    if not _COMPILED:
        from .fastloop import FastLoopBuildError, load_library  # noqa: PLC0415 - compiles on first use

        try:
            load_library()
            _COMPILED.append(None)
        except (FastLoopBuildError, OSError) as exc:
            _COMPILED.append(str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__)
            if log is not None:
                log(f"note: the compiled stepping loop is not available ({_COMPILED[0]}); "
                    "using the Python loop (--engine python)")
    return _COMPILED[0] is None


def rows_written(values: np.ndarray) -> int:
    """Leading rows of a NaN-prefilled record array that the compiled loop has written (it writes row
    after row). A row counts as written when any of its values is not NaN; used for progress only."""
    lo, hi = 0, len(values)
    while lo < hi:
        mid = (lo + hi) // 2
        if np.isnan(values[mid]).all():
            hi = mid
        else:
            lo = mid + 1
    return lo


class _ProgressWatcher(threading.Thread):
    """Reports progress while the compiled loop, which releases the GIL, writes the record array."""

    def __init__(self, values: np.ndarray, n_steps: int, progress: Callable[[float], None]):
        super().__init__(name="vsj-cosim-progress", daemon=True)
        self.values, self.n_steps, self.progress = values, n_steps, progress
        self.finished = threading.Event()

    def run(self) -> None:
        while not self.finished.wait(PROGRESS_INTERVAL):
            done = max(rows_written(self.values) - 1, 0)
            self.progress(min(done / max(self.n_steps, 1), 1.0))

    def stop(self) -> None:
        self.finished.set()
        self.join()


def _run_compiled(scenario: Scenario, order: list[str], seq: list[_Runtime], lay: _Layout,
                  progress: Callable[[float], None] | None, logger: _Logger) -> int:
    """Step in vsj_cosim.fastloop (same calls as _loop_*), copy its record into lay.records; returns the
    number of steps done. Raises _StepFailure (after copying the rows recorded until then)."""
    from .fastloop import LoopError, run_plan, scenario_tables  # noqa: PLC0415

    conns, rec = scenario_tables(scenario, order)
    n_steps = scenario.n_steps
    out = np.full((n_steps + 1, len(rec)), np.nan) if progress is not None else None
    watcher = _ProgressWatcher(out, n_steps, progress) if progress is not None and len(rec) else None
    if watcher is not None:
        watcher.start()
    try:
        res = run_plan([rt.slave for rt in seq], conns, range(len(seq)), algorithm=scenario.algorithm,
                       start_time=scenario.start_time, step=scenario.step, n_steps=n_steps, record=rec, out=out)
    except LoopError as err:
        _count_warnings(logger, err.n_warnings)
        _copy_record(scenario, lay, err.values)
        raise _StepFailure(order[err.instance], err.function, err.time, err.status, err.steps_done + 1) from None
    finally:
        if watcher is not None:
            watcher.stop()
    _count_warnings(logger, res.n_warnings)
    _copy_record(scenario, lay, res.values)
    return n_steps


def _copy_record(scenario: Scenario, lay: _Layout, values: np.ndarray) -> None:
    """The compiled loop's record (float64, Integer/Boolean as exact 0/1/n doubles) into the per-type arrays."""
    rows = values.shape[0]
    for j, ref in enumerate(scenario.record):
        t, col = lay.column[ref]
        lay.records[t][:rows, col] = values[:, j]


def _count_warnings(logger: _Logger, n: int) -> None:
    """The compiled loop counts fmi2Warning returns without their instance or time."""
    if n:
        logger.log(f"warning: {n} fmi2 call(s) returned fmi2Warning during the stepping loop "
                   "(--engine python reports each one's instance and time)")
        logger.warnings["(stepping loop)"] = logger.warnings.get("(stepping loop)", 0) + n


class _StepFailure(Exception):
    def __init__(self, inst: str, function: str, time: float, status: int, k: int):
        self.inst, self.function, self.time, self.status, self.k = inst, function, time, status, k


def _call(logger: _Logger, inst: str, t: float, function: str, fn, *args):
    try:
        return fn(*args)
    except fmi1.FMICallException as exc:
        raise _fail(logger, inst, function, t, exc.status) from None


def _set_parameters(logger: _Logger, rt: _Runtime, params: dict, table: dict, t0: float) -> None:
    groups: dict[str, tuple[list[int], list]] = {}
    for name, value in params.items():
        info = table[name]
        key = "String" if info.type == "String" else BASE[info.type]
        vrs, vals = groups.setdefault(key, ([], []))
        vrs.append(info.vr)
        vals.append(value)
    setters = {"Real": rt.slave.setReal, "Integer": rt.slave.setInteger, "Boolean": rt.slave.setBoolean,
               "String": rt.slave.setString}
    for key, (vrs, vals) in groups.items():
        _call(logger, rt.name, t0, f"fmi2Set{key}", setters[key], vrs, vals)


def _exchange(logger: _Logger, rt: _Runtime, t: float) -> None:
    """Set this instance's inputs from the store, then fetch its outputs into it (initialization)."""
    for fn, c, vr, n, buf, src, idx, view in rt.setters:
        np.take(src, idx, out=view)
        st = fn(c, vr, n, buf)
        if st > fmi2.fmi2Warning:
            raise _fail(logger, rt.name, fn.__name__, t, st)
    for fn, c, vr, n, buf in rt.getters:
        st = fn(c, vr, n, buf)
        if st > fmi2.fmi2Warning:
            raise _fail(logger, rt.name, fn.__name__, t, st)


def _fetch(logger: _Logger, rt: _Runtime, t: float) -> None:
    for fn, c, vr, n, buf in rt.getters:
        st = fn(c, vr, n, buf)
        if st > fmi2.fmi2Warning:
            raise _fail(logger, rt.name, fn.__name__, t, st)


def _warn_status(logger: _Logger, rt: _Runtime, function: str, t: float) -> None:
    logger.warn(rt.name, f"{function} returned fmi2Warning at t = {t:.9g} s")


def _loop_gauss_seidel(seq, records, store_np, types, n_steps, t0, h, progress, every, logger) -> int:
    take = np.take
    rec = [(records[t], store_np[t]) for t in types]
    countdown = every
    for k in range(1, n_steps + 1):
        t = t0 + (k - 1) * h
        for rt in seq:
            for fn, c, vr, n, buf, src, idx, view in rt.setters:
                take(src, idx, out=view)
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, logger, rt, fn.__name__, t, k)
            st = rt.do_step(rt.c, t, h, 1)
            if st:
                _check(st, logger, rt, "fmi2DoStep", t, k)
            for fn, c, vr, n, buf in rt.getters:
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, logger, rt, fn.__name__, t0 + k * h, k)
        for r, s in rec:
            r[k] = s
        countdown -= 1
        if not countdown:
            countdown = every
            if progress is not None:
                progress(k / n_steps)
    return n_steps


def _loop_jacobi(seq, records, store_np, types, n_steps, t0, h, progress, every, logger) -> int:
    take = np.take
    rec = [(records[t], store_np[t]) for t in types]
    countdown = every
    for k in range(1, n_steps + 1):
        t = t0 + (k - 1) * h
        for rt in seq:  # every instance reads the outputs of t before anyone steps
            for fn, c, vr, n, buf, src, idx, view in rt.setters:
                take(src, idx, out=view)
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, logger, rt, fn.__name__, t, k)
        for rt in seq:
            st = rt.do_step(rt.c, t, h, 1)
            if st:
                _check(st, logger, rt, "fmi2DoStep", t, k)
        for rt in seq:
            for fn, c, vr, n, buf in rt.getters:
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, logger, rt, fn.__name__, t0 + k * h, k)
        for r, s in rec:
            r[k] = s
        countdown -= 1
        if not countdown:
            countdown = every
            if progress is not None:
                progress(k / n_steps)
    return n_steps


def _check(status: int, logger: _Logger, rt: _Runtime, function: str, t: float, k: int) -> None:
    """Off the fast path: fmi2Warning is logged, anything worse stops the run."""
    if status == fmi2.fmi2Warning:
        _warn_status(logger, rt, function, t)
        return
    raise _StepFailure(rt.name, function, t, status, k)


def _result(scenario: Scenario, lay: _Layout, k_done: int, order, reason, logger, started, error: str) -> Result:
    rows = max(k_done + 1, 0)
    time = scenario.start_time + np.arange(rows) * scenario.step
    values = {}
    for ref in scenario.record:
        t, j = lay.column[ref]
        col = lay.records[t][:rows, j]
        values[ref] = col.astype(bool) if t == "Boolean" else col.copy()
    units = {ref: scenario.unit(ref) for ref in scenario.record}
    return Result(time=time, values=values, units=units, algorithm=scenario.algorithm, order=list(order),
                  order_reason=reason, complete=not error, error=error, warnings=sum(logger.warnings.values()),
                  wall_time=_time.perf_counter() - started, steps=max(k_done, 0))
