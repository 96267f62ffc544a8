"""The co-simulation master: runs any FMI 2.0 co-simulation FMUs wired by a Scenario.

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
- "c" (default): vsj_cosim.master.fastloop's compiled loop calls the FMUs' fmi2 functions directly.
- "python": vsj_cosim.master.step_python, ctypes calls on prebuilt arrays plus one numpy take (with out=) per
  push batch; for debugging. Both make the same fmi2 calls in the same order, with the same
  arguments, so their records are identical bit for bit (tests/master/test_master_engine.py).

Setup: model descriptions come from vsj_cosim.fmi.fmus' per-process cache and each FMU is extracted once
into a persistent cache keyed by the file's content hash (vsj_cosim.fmi.fmus.unzipped), so a run does not
unzip or delete anything; each FMU library stays loaded, with its function signatures, for the
process (vsj_cosim.fmi.fmpy_adapter.FMU2SlaveCached). docs/performance.md, "Setup", has the figures.

This module orchestrates a run; the parts live in vsj_cosim.master.plan and .layout (the plan, where
values are kept and recorded), vsj_cosim.fmi.slaves (loading and instantiating FMUs), vsj_cosim.fmi.log
(the FMUs' messages), vsj_cosim.master.step_python and .step_compiled (the two backends).
"""
from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..fmi import log as fmu_log, slaves
from . import BACKENDS
from ..errors import SimulationError
from ..fmi.log import FmuLog
from ..fmi.types import WARNING
from .step_compiled import compiled_loop_available, rows_written, run_compiled
from .step_python import StepFailure, run_python
from ..system.scenario import Scenario
from ..fmi.fmpy_adapter import FMU2SlaveCached
from ..fmi.slaves import LoadedInstance
from .layout import Layout, plan_layout, prebuild_calls

__all__ = ["BACKENDS", "FMU2SlaveCached", "Result", "compiled_loop_available", "plan_order", "rows_written",
           "run_scenario"]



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


def _initialize(seq: list[LoadedInstance], messages: FmuLog, t0: float) -> None:
    """Enter initialization, fetch every source value, pass outputs to inputs (once per instance, so chains
    settle), exit, and fetch the values of t0."""
    for rt in seq:
        slaves.call(messages, rt.name, t0, "fmi2EnterInitializationMode", rt.slave.enterInitializationMode)
    for rt in seq:  # every source value first, so no input is set from an empty store
        _fetch(messages, rt, t0)
    for _ in range(len(seq)):
        for rt in seq:
            _push_then_fetch(messages, rt, t0)
    for rt in seq:
        slaves.call(messages, rt.name, t0, "fmi2ExitInitializationMode", rt.slave.exitInitializationMode)
    for rt in seq:
        _push_then_fetch(messages, rt, t0)


def _push_then_fetch(messages: FmuLog, rt: LoadedInstance, t: float) -> None:
    """Set this instance's inputs from the store, then fetch its outputs into it (initialization)."""
    for fn, c, vr, n, buf, src, idx, view in rt.pushes:
        np.take(src, idx, out=view)
        st = fn(c, vr, n, buf)
        if st > WARNING:
            raise messages.failure(rt.name, fn.__name__, t, st)
    _fetch(messages, rt, t)


def _fetch(messages: FmuLog, rt: LoadedInstance, t: float) -> None:
    for fn, c, vr, n, buf in rt.fetches:
        st = fn(c, vr, n, buf)
        if st > WARNING:
            raise messages.failure(rt.name, fn.__name__, t, st)


def run_scenario(scenario: Scenario, progress: Callable[[float], None] | None = None,
                 log: Callable[[str], None] | None = None, engine: str = "c",
                 stream: Callable[[np.ndarray, int], None] | None = None) -> Result:
    """Run one scenario (no sweep). Raises SimulationError, whose .partial holds the rows recorded so far.

    engine: "c" steps in the compiled loop (falls back to "python", with a one-line notice through
    `log`, if it cannot be compiled), "python" in the pure-Python loop. progress(fraction) is called
    during the run and with 1.0 at its end (from a helper thread while the compiled loop runs).
    stream(record, n): the compiled loop's rows while it steps (vsj_cosim.master.step_compiled); the
    Python loop does not call it."""
    if engine not in BACKENDS:
        raise ValueError(f"engine {engine!r} must be one of {', '.join(BACKENDS)}")
    log = log or (lambda msg: print(msg, file=sys.stderr))
    if engine == "c" and not compiled_loop_available(log):
        engine = "python"
    order, reason = plan_order(scenario)
    messages = FmuLog(log)
    callbacks = fmu_log.activate(messages)
    lay = plan_layout(scenario, order)
    runtimes: list[LoadedInstance] = []
    k_done = -1
    started = _time.perf_counter()

    def result(error: str) -> Result:
        res = _result(scenario, lay, k_done, order, reason, messages, started, error)
        res.engine = engine
        return res

    try:
        for inst in order:
            runtimes.append(slaves.instantiate(scenario, inst, callbacks, messages))
        for position, rt in enumerate(runtimes):
            prebuild_calls(rt, position, lay)
        _initialize(runtimes, messages, scenario.start_time)
        for t in lay.active_types:
            lay.records[t][0] = lay.store_np[t]
        k_done = 0
        loop_start = _time.perf_counter()
        try:
            if engine == "c":
                k_done = run_compiled(scenario, runtimes, lay, progress, messages, stream)
            else:
                k_done = run_python(scenario, runtimes, lay, progress, messages)
        except StepFailure as f:
            k_done = f.k - 1
            raise messages.failure(f.inst, f.function, f.time, f.status) from None
        loop_time = _time.perf_counter() - loop_start
        slaves.terminate(runtimes, messages, scenario.stop_time)
        if progress is not None:
            progress(1.0)
        res = result("")
        res.loop_time = loop_time
        return res
    except SimulationError as exc:
        exc.partial = result(str(exc)) if k_done >= 0 else None
        raise
    finally:
        slaves.free(runtimes)
        fmu_log.deactivate()


def _result(scenario: Scenario, lay: Layout, k_done: int, order: list[str], reason: str, messages: FmuLog,
            started: float, error: str) -> Result:
    rows = max(k_done + 1, 0)
    time = scenario.start_time + np.arange(rows) * scenario.step
    values = {}
    for ref in scenario.record:
        t, j = lay.column[ref]
        col = lay.records[t][:rows, j]
        values[ref] = col.astype(bool) if t == "Boolean" else col.copy()
    units = {ref: scenario.unit(ref) for ref in scenario.record}
    return Result(time=time, values=values, units=units, algorithm=scenario.algorithm, order=list(order),
                  order_reason=reason, complete=not error, error=error, warnings=sum(messages.warnings.values()),
                  wall_time=_time.perf_counter() - started, steps=max(k_done, 0))
