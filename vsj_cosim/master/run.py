"""The co-simulation master: runs FMI 1.0, 2.0 and 3.0 co-simulation FMUs, mixed, wired by a Scenario.

Sampling convention (as fmpy.simulate_fmu): one row at start_time, right after initialization, then one
row after every communication step, so a run has n_steps + 1 rows at t_k = start_time + k * step.
Recorded inputs hold the value the FMU was given for the step that just ended.

Algorithms:
- gauss-seidel (default): instances step one after another in an order taken from the connection graph
  (topological; a cycle is broken at the instance declared first in the scenario); each instance's inputs
  are set from the newest outputs, i.e. those its upstream instances produced in this same step.
- jacobi: every instance steps on the outputs of the previous communication point.

Backends (`engine=`, `vsj-cosim run --engine`; the stepping loop only: fmpy reads, extracts, loads and
instantiates, and the master initializes, in both). Both step the one plan of vsj_cosim.master.plan
(fetch and push batches over one store per type):
- "c" (default): vsj_cosim.master.fastloop's compiled loop calls the FMUs' fmi1/fmi2/fmi3 functions directly.
- "python": vsj_cosim.master.step_python, ctypes calls on prebuilt arrays plus one numpy take (with out=) per
  push batch; for debugging. Both make the same fmi2 calls in the same order, with the same
  arguments, so their records are identical bit for bit (tests/master/test_master_engine.py).

Setup: model descriptions come from vsj_cosim.fmi.fmus' per-process cache and each FMU is extracted once
into a persistent cache keyed by the file's content hash (vsj_cosim.fmi.fmus.unzipped), so a run does not
unzip or delete anything; each FMU library stays loaded, with its function signatures, for the
process (vsj_cosim.fmi.fmpy_adapter.FMU2SlaveCached). docs/performance.md, "Setup", has the figures. A
sweep worker passes `instances`: the previous combination's instances, reset instead of instantiated anew.

How a run ends (vsj_cosim.result.RunResult.status): "complete"; "terminated" when an FMU asks to end it
(fmi2Discard + fmi2Terminated, fmi3DoStep's terminateSimulation: the rows so far, a normal end); "error"
(SimulationError, whose .partial keeps the rows) for a failed call or a NaN/Inf output
(experiment.on_nonfinite = "stop"). Input tables (vsj_cosim.system.inputs) are store slots written before
each step; String variables go through vsj_cosim.master.strings at the same call points in both backends.

This module orchestrates a run; the parts live in vsj_cosim.master.plan and .layout (the plan, where
values are kept and recorded), vsj_cosim.fmi.slaves (loading and instantiating FMUs), vsj_cosim.fmi.log
(the FMUs' messages), vsj_cosim.master.step_python and .step_compiled (the two backends).
"""
from __future__ import annotations

import heapq
import sys
import time as _time
from typing import Callable, Sequence

import numpy as np

from ..fmi import log as fmu_log, slaves
from . import BACKENDS
from ..errors import SimulationError
from ..fmi.log import FmuLog
from ..fmi.types import ERROR, KINDS, WARNING
from .step_compiled import compiled_loop_available, rows_written, run_compiled
from ..result import RunResult
from .step_python import LoopEnd, StepFailure, loop_change, not_converged, run_python, slot_values
from .pacing import describe as describe_pacing
from .strings import StringFailure
from ..system.scenario import Scenario
from ..fmi.fmpy_adapter import FMU2SlaveCached
from ..fmi.instance_cache import InstanceCache
from ..fmi.slaves import LoadedInstance
from .layout import Layout, int_store_overflow, plan_layout, prebuild_calls
from .loops import algebraic_loops
from .adaptive import AdaptiveStep
from .observer import Observer, RunStart, progress_to, stream_to
from .plan import numeric_record

__all__ = ["BACKENDS", "FMU2SlaveCached", "Result", "compiled_loop_available", "plan_order", "rows_written",
           "run_scenario"]



Result = RunResult  # the one result type of a run (vsj_cosim.master.result)


def plan_order(scenario: Scenario) -> tuple[list[str], str]:
    """Gauss-Seidel order: explicit experiment.order, else topological over the connections."""
    names = list(scenario.system.instances)
    if scenario.experiment.order:
        return list(scenario.experiment.order), "as given by experiment.order"
    # At each pick: the first-declared instance whose upstream instances are all placed, else (a feedback loop)
    # the first-declared one not placed. Kahn's algorithm with a heap of declaration indices picks the same, in
    # O((instances + connections) log instances) (issue 25: the scan per pick was cubic, 3000 components > 120 s).
    index = {n: i for i, n in enumerate(names)}
    downstream: list[set[int]] = [set() for _ in names]
    for c in scenario.system.connections:
        if c.src_instance != c.dst_instance:
            downstream[index[c.src_instance]].add(index[c.dst_instance])
    waiting = [0] * len(names)  # upstream instances not placed yet
    for targets in downstream:
        for d in targets:
            waiting[d] += 1
    ready = [i for i, w in enumerate(waiting) if w == 0]
    heapq.heapify(ready)
    placed = [False] * len(names)
    order: list[str] = []
    broken: list[str] = []
    first_unplaced = 0
    while len(order) < len(names):
        while ready and placed[ready[0]]:
            heapq.heappop(ready)
        if ready:
            pick = heapq.heappop(ready)
        else:  # a feedback loop: step the first-declared remaining instance on older inputs
            while placed[first_unplaced]:
                first_unplaced += 1
            pick = first_unplaced
            broken.append(names[pick])
        placed[pick] = True
        order.append(names[pick])
        for d in downstream[pick]:
            waiting[d] -= 1
            if waiting[d] == 0 and not placed[d]:
                heapq.heappush(ready, d)
    reason = "from the connection graph"
    if broken:
        reason += "; feedback loop broken at " + ", ".join(broken) + " (declared first: it steps on the previous " \
                  "outputs of its upstream instances)"
    return order, reason


def _started(observers: list[Observer], scenario: Scenario, engine: str) -> None:
    start = RunStart(scenario.name, tuple(scenario.experiment.record), tuple(numeric_record(scenario)),
                     {ref: scenario.system.unit(ref) for ref in scenario.experiment.record}, scenario.experiment.start_time, scenario.experiment.step,
                     scenario.experiment.n_steps, engine)
    for observer in observers:
        observer.run_started(start)


def model_exchange_instances(scenario: Scenario) -> list[str]:
    """The instances run through their FMU's Model Exchange interface (vsj_cosim.fmi.model_exchange)."""
    return [n for n, spec in scenario.system.instances.items() if getattr(spec, "interface", "CS") == "ME"]


def _setup(scenario: Scenario, inst: str) -> slaves.InstanceSetup:
    """What fmi.slaves needs to instantiate instance `inst` of the scenario."""
    spec = scenario.system.instances[inst]
    return slaves.InstanceSetup(inst, spec.fmu, scenario.system.variables[inst], spec.parameters, list(spec.logging),
                                scenario.experiment.tolerance_of(inst), scenario.experiment.start_time, scenario.experiment.stop_time,
                                getattr(spec, "interface", "CS"), getattr(spec, "solver", None))


def _initialize(seq: list[LoadedInstance], messages: FmuLog, t0: float, strings=None, iterate=None,
                slots: dict | None = None, store_np: dict | None = None) -> None:
    """Enter initialization, fetch every source value, pass outputs to inputs (up to once per instance, so chains
    settle; with [experiment.iterate], then until the inputs converge), exit, and fetch the values of t0."""
    for rt in seq:
        slaves.call(messages, rt.name, t0, f"{rt.prefix}EnterInitializationMode", rt.enter_initialization_mode)
    for rt in seq:  # every source value first, so no input is set from an empty store
        _fetch(messages, rt, t0, strings)
    # A pass that leaves every store as it found it (bit for bit) is a fixed point: the next pass would set the same
    # inputs and fetch the same outputs, so the passes stop there; the values are those of all len(seq) passes
    # (issue 25: n passes of n instances, n^2 calls, took minutes for 3000 components; an order that follows the
    # connections settles in 2 passes). String values are not in the numeric stores: with them, every pass runs.
    settle = store_np is not None and strings is None
    for _ in range(len(seq)):
        before = [a.tobytes() for a in store_np.values()] if settle else None
        for rt in seq:
            _push_then_fetch(messages, rt, t0, strings)
        if settle and before == [a.tobytes() for a in store_np.values()]:
            break
    if iterate is not None and slots:
        _iterate_initialization(seq, messages, t0, strings, iterate, slots, store_np)
    for rt in seq:
        slaves.call(messages, rt.name, t0, "fmi1InitializeSlave" if rt.fmi_version == 1 else
                    f"{rt.prefix}ExitInitializationMode", rt.exit_initialization_mode)
    for rt in seq:
        _push_then_fetch(messages, rt, t0, strings)


def _iterate_initialization(seq: list[LoadedInstance], messages: FmuLog, t0: float, strings, iterate,
                            slots: dict, store_np: dict) -> None:
    """More passes of _push_then_fetch until no output closing an algebraic loop changes by more than the
    tolerance from one pass to the next."""
    for _ in range(iterate.max_iterations):
        before = slot_values(store_np, slots)
        for rt in seq:
            _push_then_fetch(messages, rt, t0, strings)
        change, where = loop_change(store_np, slots, before)
        if change <= iterate.tolerance:
            return
    raise SimulationError(not_converged(iterate, t0, change, where) + " (in initialization)", "",
                          "experiment.iterate", t0, ERROR)


def loop_slots(scenario: Scenario, order: list[str], lay: Layout) -> dict:
    """Store type -> the store indices of the outputs that close the scenario's algebraic loops."""
    out: dict[str, list[int]] = {}
    for loop in algebraic_loops(scenario):
        for src, _dst in loop.links:
            inst, var = src.split(".", 1)
            info = scenario.system.variables[inst][var]
            t, index = lay.output_slot(order.index(inst), info.vr, info.kind)
            if index not in out.setdefault(t, []):
                out[t].append(index)
    return {t: np.array(sorted(idx), dtype=np.intp) for t, idx in out.items()}


def _push_then_fetch(messages: FmuLog, rt: LoadedInstance, t: float, strings=None) -> None:
    """Set this instance's inputs from the store, then fetch its outputs into it (initialization)."""
    for fn, c, vr, n, buf, src, idx, view in rt.pushes:
        np.take(src, idx, out=view)
        st = fn(c, vr, n, buf)
        if st > WARNING:
            raise messages.failure(rt.name, fn.__name__, t, st)
    if strings is not None:
        _string_call(messages, strings.push, rt, t)
    _fetch(messages, rt, t, strings)


def _call_failure(messages: FmuLog, rt: LoadedInstance, function: str, t: float, status: int) -> SimulationError:
    """The error of a failed call: the master's own limit where a valid FMI 3.0 integer did not fit its int store
    (layout.int_store_overflow), else the FMU's failure quoting its messages."""
    why = int_store_overflow(rt, function, t) if status == ERROR else None
    if why is not None:
        return SimulationError(why, rt.name, function, t, status)
    return messages.failure(rt.name, function, t, status)


def _fetch(messages: FmuLog, rt: LoadedInstance, t: float, strings=None) -> None:
    for fn, c, vr, n, buf in rt.fetches:
        st = fn(c, vr, n, buf)
        if st > WARNING:
            raise _call_failure(messages, rt, fn.__name__, t, st)
    if strings is not None:
        _string_call(messages, strings.fetch, rt, t)


def _string_call(messages: FmuLog, call, rt: LoadedInstance, t: float) -> None:
    try:
        call(rt.position)
    except StringFailure as f:
        raise messages.failure(rt.name, f.function, t, f.status) from None


def check_engine(scenario: Scenario, engine: str) -> None:
    """ScenarioError if the scenario asks for what the engine does not do (before anything runs, a sweep's too).
    Nothing today: both loops iterate algebraic loops ([experiment.iterate]), step multi-rate instances and take
    adaptive communication steps ([experiment.adaptive]), alike bit for bit."""
    return None


def run_scenario(scenario: Scenario, progress: Callable[[float], None] | None = None,
                 log: Callable[[str], None] | None = None, engine: str = "c",
                 stream: Callable[[np.ndarray, int], None] | None = None,
                 instances: InstanceCache | None = None, observers: Sequence[Observer] = ()) -> Result:
    """Run one scenario (no sweep). Raises SimulationError, whose .partial holds the rows recorded so far.

    engine: "c" steps in the compiled loop (falls back to "python", with a one-line notice through
    `log`, if it cannot be compiled), "python" in the pure-Python loop. progress(fraction) is called
    during the run and with 1.0 at its end (from a helper thread while the compiled loop runs).
    stream(record, n): the compiled loop's rows while it steps (vsj_cosim.master.step_compiled); the
    Python loop does not call it. instances: a sweep worker's kept instances (vsj_cosim.fmi.instance_cache),
    reset and reused where they fit; this run's are kept there afterwards if it ends "complete".
    observers: vsj_cosim.master.observer.Observer objects told of the run's start, progress, rows and end."""
    if engine not in BACKENDS:
        raise ValueError(f"engine {engine!r} must be one of {', '.join(BACKENDS)}")
    log = log or (lambda msg: print(msg, file=sys.stderr))
    if engine == "c" and model_exchange_instances(scenario):
        engine = "python"
        log(f"note: the Python loop steps this run: the compiled loop cannot call the Model Exchange integrator "
            f"of {', '.join(model_exchange_instances(scenario))}")
    check_engine(scenario, engine)
    if engine == "c" and not compiled_loop_available(log):
        engine = "python"
    observers = list(observers)
    if observers:  # none: the callbacks are the caller's own, as they always were
        progress, stream = progress_to(progress, observers), stream_to(stream, observers)
    order, reason = plan_order(scenario)
    if scenario.experiment.iterate is None:  # iterated, a loop is solved: nothing to warn of
        for loop in algebraic_loops(scenario):  # said once per run; a sweep's workers run with their log silenced
            log(loop.warning())
    messages = FmuLog(log)
    callbacks = fmu_log.activate(messages)
    lay = plan_layout(scenario, order, every_row=engine == "python")
    runtimes: list[LoadedInstance] = []
    k_done = -1
    started = _time.perf_counter()

    def result(error: str, keep_last: bool = False) -> Result:
        res = _result(scenario, lay, k_done, order, reason, messages, started, error, keep_last or bool(error))
        res.engine = engine
        return res

    end: LoopEnd | None = None
    told: list[Observer] = []  # the observers told that the run started, to be told that it ended
    clean = False  # every instance terminated after a complete run: fit to be reset for the next one

    try:
        for inst in order:
            runtimes.append(slaves.instantiate(_setup(scenario, inst), callbacks, messages, instances))
        for position, rt in enumerate(runtimes):
            prebuild_calls(rt, position, lay)
            rt.position = position
        if lay.strings is not None:
            lay.strings.seq = runtimes
        if lay.table:  # input tables: the values at start_time, set in initialization mode
            lay.set_table_row(lay.table_init)
        slots = loop_slots(scenario, order, lay) if scenario.experiment.iterate is not None else {}
        _initialize(runtimes, messages, scenario.experiment.start_time, lay.strings, scenario.experiment.iterate, slots, lay.store_np)
        for t in lay.active_types:
            lay.records[t][0] = lay.store_np[t]
        if lay.strings is not None:
            lay.strings.record(0)
        k_done = 0
        if observers:
            _started(observers, scenario, engine)
            told = observers
        loop_start = _time.perf_counter()
        try:
            if engine == "c":
                end = run_compiled(scenario, runtimes, lay, progress, messages, stream, slots)
            else:
                around = None
                if scenario.experiment.adaptive is not None:
                    def around(step):
                        return AdaptiveStep(step, runtimes, scenario.experiment.adaptive, lay)
                end = run_python(scenario, runtimes, lay, progress, messages, slots, around)
            k_done = end.steps
        except StepFailure as f:
            k_done = f.k - 1
            if f.message:
                raise SimulationError(f.message, f.inst, f.function, f.time, f.status) from None
            raise _call_failure(messages, next(rt for rt in runtimes if rt.name == f.inst), f.function, f.time,
                                f.status) from None
        loop_time = _time.perf_counter() - loop_start
        if end.status == "nonfinite":
            raise _nonfinite_error(scenario, lay, order, end)
        if end.status == "interrupted":
            raise Interrupted(end.time)
        t_end = _end_time(scenario, runtimes, end)
        slaves.terminate(runtimes, messages, t_end)
        clean = end.status == "complete"
        if progress is not None:
            progress(1.0)
        res = result("", keep_last=end.status == "terminated")
        res.loop_time = loop_time
        if end.adaptive is not None:
            res.adaptive = end.adaptive
            messages.log(f"adaptive step: {end.adaptive['accepted']} steps kept, {end.adaptive['rejected']} "
                         f"rejected, {end.adaptive['do_steps']} doStep calls, estimated coupling error "
                         f"{end.adaptive['error_estimate']:.3g}")
        if end.pacing is not None:
            res.pacing = end.pacing
            messages.log(describe_pacing(end.pacing))
        if end.status == "terminated":
            res.status, res.status_instance, res.status_time = "terminated", end.instance, t_end
            res.time[-1] = t_end
            messages.log(f"note: {end.instance} ended the run at t = {t_end!r} s (the FMU asked to terminate)")
        elif scenario.options.on_nonfinite == "warn":
            _warn_nonfinite(res, messages)
        ended, told = told, []  # an observer that raises here is not told again that the run ended
        for observer in ended:
            observer.run_ended(res)
        return res
    except SimulationError as exc:
        exc.partial = result(str(exc)) if k_done >= 0 else None
        if isinstance(exc, Interrupted) and exc.partial is not None:
            exc.partial.status = "interrupted"
        if exc.partial is not None and getattr(exc, "time", None) is not None:
            exc.partial.status_instance, exc.partial.status_time = getattr(exc, "instance", ""), exc.time
        for observer in told:
            observer.run_ended(exc.partial)
        raise
    except BaseException:  # not a failure of the run's (e.g. MemoryError): no result, but files to close
        for observer in told:
            observer.run_ended(None)
        raise
    finally:
        slaves.release(runtimes, instances if clean else None)
        fmu_log.deactivate()


def _result(scenario: Scenario, lay: Layout, k_done: int, order: list[str], reason: str, messages: FmuLog,
            started: float, error: str, keep_last: bool) -> Result:
    rows = max(k_done + 1, 0)
    keep = _kept_rows(rows, scenario.experiment.record_every, keep_last)
    time = scenario.experiment.start_time + np.arange(rows)[keep] * scenario.experiment.step
    values = {}
    for ref in scenario.experiment.record:
        if ref not in lay.column:  # a String: an object array of str
            values[ref] = lay.strings.records[ref][keep]
            continue
        values[ref] = lay.recorded(ref, keep)
    units = {ref: scenario.system.unit(ref) for ref in scenario.experiment.record}
    return Result(time=time, values=values, units=units, algorithm=scenario.experiment.algorithm, order=list(order),
                  order_reason=reason, status="error" if error else "complete", error=error,
                  warnings=sum(messages.warnings.values()), wall_time=_time.perf_counter() - started,
                  steps=max(k_done, 0))


def _kept_rows(rows: int, every: int, keep_last: bool) -> slice | np.ndarray:
    """The rows kept with experiment.record_interval (every `every`-th row, as fmpy's output_interval);
    all rows without it. The last row of a run that failed or was terminated is always kept. A slice
    (the result's columns are then views of the record) unless that last row is out of step."""
    if rows and (rows - 1) % every and keep_last:
        return np.append(np.arange(0, rows, every), rows - 1)
    return slice(0, rows, every)


def _end_time(scenario: Scenario, runtimes: list[LoadedInstance], end: LoopEnd) -> float:
    """Where the run ended: stop_time; for a terminated run, the time the FMU reached (FMI 2.0:
    fmi2LastSuccessfulTime, as fmpy.simulate_fmu records it; FMI 3.0: the end of the step)."""
    if end.status != "terminated":
        return scenario.experiment.stop_time
    t_next = scenario.experiment.start_time + end.steps * scenario.experiment.step
    rt = next(r for r in runtimes if r.name == end.instance)
    if rt.fmi_version >= 3:
        return t_next
    try:
        return float(rt.slave.getRealStatus(slaves.fmi2.fmi2LastSuccessfulTime))
    except Exception:  # an FMU that does not report it: the end of the step
        return t_next


def _nonfinite_name(scenario: Scenario, lay: Layout, order: list[str], index: int) -> str:
    """The "inst.var" at `index` of the Real store."""
    for position, batches in enumerate(lay.plan.fetch):
        for b in batches:
            if b.type == 0 and b.offset <= index < b.offset + len(b.vrs):
                inst, vr = order[position], b.vrs[index - b.offset]
                name = next(v.name for v in scenario.system.variables[inst].values() if v.vr == vr and v.kind == KINDS[b.kind])
                return f"{inst}.{name}"
    return f"Real store index {index}"


class Interrupted(SimulationError):
    """Ctrl-C stopped the Python loop; `partial` keeps the rows (status "interrupted")."""

    def __init__(self, time: float):
        Exception.__init__(self, f"interrupted at t = {time!r} s")
        self.instance, self.function, self.time, self.status, self.log, self.partial = "", "", time, 0, [], None


class NonFiniteError(SimulationError):
    """An output became NaN or Inf (experiment.on_nonfinite = "stop"); `partial` keeps the rows, that one last."""

    def __init__(self, ref: str, time: float):
        inst = ref.split(".", 1)[0]
        Exception.__init__(self, f"{ref} is not finite at t = {time!r} s (the run stops on a NaN or Inf output; "
                                 "experiment.on_nonfinite = \"warn\" carries on)")
        self.instance, self.function, self.time, self.status, self.log, self.partial = inst, "", time, 0, [], None
        self.variable = ref


def _nonfinite_error(scenario: Scenario, lay: Layout, order: list[str], end: LoopEnd) -> NonFiniteError:
    return NonFiniteError(_nonfinite_name(scenario, lay, order, end.store_index), end.time)


def _warn_nonfinite(res: Result, messages: FmuLog) -> None:
    """on_nonfinite = "warn": one warning per recorded variable that was NaN or Inf, with its first time."""
    for ref, col in res.values.items():
        if col.dtype.kind == "f" and not np.isfinite(col).all():
            k = int(np.flatnonzero(~np.isfinite(col))[0])
            messages.warn(ref.split(".", 1)[0], f"{ref} is not finite from t = {float(res.time[k])!r} s on")
    res.warnings = sum(messages.warnings.values())
