"""The pure-Python backend (engine "python", for debugging): it executes the plan's operations
(vsj_cosim.master.ops, an algorithm's) with the plan's fetch and push batches (vsj_cosim.master.layout) as ctypes
calls on prebuilt arrays plus one numpy take (with out=) per push batch. It makes the same fmi2 calls, in the
same order and with the same arguments, as the compiled backend (vsj_cosim.master.fastloop), which executes
the same plan."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..fmi.log import FmuLog
from ..fmi.slaves import TERMINATED, LoadedInstance
from ..fmi.types import DISCARD, ERROR, WARNING
from ..system.scenario import Scenario
from .layout import Layout
from .ops import FETCH, PUSH, STEP, Operation, cycle, due
from .pacing import Pacer
from .states import FmuStates, StateFailure
from .strings import StringFailure


class StepFailure(Exception):
    """An FMI call in the stepping loop returned worse than fmi2Warning; k is the step it failed in. `message`:
    the failure's own wording where it is not an FMI call's (an iteration that did not converge)."""

    def __init__(self, inst: str, function: str, time: float, status: int, k: int, message: str = ""):
        self.inst, self.function, self.time, self.status, self.k = inst, function, time, status, k
        self.message = message


@dataclass
class LoopEnd:
    """How a stepping loop ended (both backends): `steps` done (rows 0..steps recorded), status
    "complete", "terminated" (instance = the one that asked, time = the step's start), "nonfinite"
    (time = the row's time, store_index = the value's index in the Real store) or "interrupted" (Ctrl-C;
    the compiled loop, which holds no GIL while it steps, reads a flag set by step_compiled.sigint_to_flag)."""
    steps: int
    status: str = "complete"
    instance: str = ""
    time: float = 0.0
    store_index: int = -1
    pacing: dict | None = None  # --real-time: master.pacing's report
    adaptive: dict | None = None  # [experiment.adaptive]: master.adaptive.AdaptiveStats.report()


class _Terminated(Exception):
    def __init__(self, rt: LoadedInstance, time: float, k: int):
        self.rt, self.time, self.k = rt, time, k


class _Interrupted(Exception):
    def __init__(self, k: int, time: float):
        self.k, self.time = k, time


class _NonFinite(Exception):
    def __init__(self, time: float, k: int, index: int):
        self.time, self.k, self.index = time, k, index


@dataclass
class LoopSettings:
    """What the stepping loop needs besides the instances and the layout."""
    n_steps: int
    start_time: float
    step: float
    log: FmuLog
    progress: Callable[[float], None] | None = None
    every: int = 1                  # steps between progress reports
    real: np.ndarray | None = None  # the Real store, when a NaN or Inf ends the run
    pacer: Pacer | None = None      # --real-time


def run_python(scenario: Scenario, seq: list[LoadedInstance], lay: Layout,
               progress: Callable[[float], None] | None, log: FmuLog, loop_slots: LoopSlots | None = None,
               around: Callable | None = None) -> LoopEnd:
    """Step every instance scenario.experiment.n_steps times into lay.records. Raises StepFailure. loop_slots: with
    [experiment.iterate], the store slots of the outputs that close algebraic loops (none: nothing iterated).
    around(step): what takes each row's step instead of the plan's step (master.adaptive.AdaptiveStep), with
    .release() and .stats."""
    exp, options = scenario.experiment, scenario.options
    n_steps = exp.n_steps
    step = plan_step(lay.plan.ops, seq)
    real = lay.store_np["Real"] if options.on_nonfinite == "stop" and "Real" in lay.active_types else None
    pacer = Pacer(options.real_time, exp.start_time) if options.real_time else None
    iteration = Iteration(step, seq, exp.iterate, loop_slots, lay.store_np) \
        if exp.iterate is not None and loop_slots else None
    if around is not None:
        iteration = around(step)
    settings = LoopSettings(n_steps, exp.start_time, exp.step, log, progress, max(1, n_steps // 100), real, pacer)
    try:
        _check_finite(real, exp.start_time, 0)
        steps = _loop(iteration or step, seq, lay, settings)
    except _Terminated as end:  # the step was completed by every other instance and every one fetched
        for t in lay.active_types:
            lay.records[t][end.k] = lay.store_np[t]
        if lay.strings is not None:
            lay.strings.record(end.k)
        return LoopEnd(end.k, "terminated", end.rt.name, end.time)
    except _NonFinite as bad:
        return LoopEnd(bad.k, "nonfinite", time=bad.time, store_index=bad.index)
    except _Interrupted as stop:
        return LoopEnd(max(stop.k, 0), "interrupted", time=stop.time)
    finally:
        if iteration is not None:
            iteration.release()
    return LoopEnd(steps, pacing=pacer.report() if pacer is not None else None,
                   adaptive=iteration.stats.report() if hasattr(iteration, "stats") else None)


StepFunction = Callable[..., None]  # step(seq, t, h, t_end, k, log, strings): base step k (1-based) from t to t_end


def plan_step(ops: Sequence[Operation], seq: list[LoadedInstance]) -> StepFunction:
    """The plan's communication step as a function: its operations (those due at base step k - 1, with step
    ratios) executed in order. An instance that asks to end the run (_Terminated) does not stop the step: the
    step's other operations run as in any other, so every instance is fetched, the terminating one as it stopped
    (FMI: its step is not completed, only fmi2Terminate may follow), and the last row never holds an instance's
    output of the step before (issue 25); the first to ask is the one named. fastloop.c's run_step does the same."""
    ops = list(ops)
    n_cycle = cycle(ops)
    # the operations of each base step of the cycle, prepared once; past a short cycle (step ratios whose least
    # common multiple is large), those of each step are picked as it comes
    lists = [[(op.code, seq[op.position], op.every) for op in due(ops, k)] for k in range(n_cycle)] \
        if n_cycle <= 64 else None

    def todo(k: int) -> list:
        if lists is not None:
            return lists[(k - 1) % n_cycle]
        return [(op.code, seq[op.position], op.every) for op in due(ops, k - 1)]

    def step(seq_, t, h, t_end, k, log, strings) -> None:
        ended = None
        for code, rt, every in todo(k):
            if code == PUSH:
                _push(rt, t, k, log, strings)
            elif code == STEP:
                st = rt.do_step(rt.c, t, h if every == 1 else h * every, 1)
                if st:
                    ended = _check_step(st, log, rt, t, k, ended)
            else:
                _fetch(rt, t_end, k, log, strings)
        if ended is not None:
            raise ended
    return step


LoopSlots = dict  # store type -> np.ndarray of the store indices of the algebraic loops' source outputs


def loop_change(store_np: dict, slots: LoopSlots, before: dict) -> tuple[float, str]:
    """The largest change of a loop's source output from `before` (type -> its values at `slots`) to the store
    now, relative to max(1, |value|), and the store type it is in (NaN counts as the largest)."""
    worst, where = 0.0, ""
    for t, idx in slots.items():
        now = store_np[t][idx].astype(np.float64)
        change = float(np.max(np.abs(now - before[t]) / np.maximum(1.0, np.abs(now))))
        if not change <= worst:
            worst, where = change, t
    return worst, where


def slot_values(store_np: dict, slots: LoopSlots) -> dict:
    return {t: store_np[t][idx].astype(np.float64) for t, idx in slots.items()}


class Iteration:
    """[experiment.iterate] around one algorithm's step, for the outputs that close algebraic loops (`slots`):
    every instance's state is saved (fmi2GetFMUstate / fmi3GetFMUState, into one state per instance,
    overwritten step after step), and the stores as they are at the step's start. The step is taken; while a
    loop's source output ends more than tolerance * max(1, |value|) away from the value its destinations
    stepped on, the states and the stores are restored, the loop's outputs set to their newest values, and the
    step taken again (a fixed-point iteration: it converges where the loop's gain is below 1). Every other
    input steps on what it would without iterating, so a loop without feed-through keeps its one-step coupling.
    `passes` counts the steps taken."""

    def __init__(self, step, seq: list[LoadedInstance], spec, slots: LoopSlots, store_np: dict):
        self.step, self.seq, self.spec, self.slots, self.store_np = step, seq, spec, slots, store_np
        self.states = FmuStates(seq)
        self.passes = 0

    def __call__(self, seq, t, h, t_end, k, log, strings) -> None:
        try:
            self.states.save()
        except StateFailure as f:
            raise StepFailure(f.inst, f.function, t, f.status, k) from None
        start = {t_: s.copy() for t_, s in self.store_np.items()}
        used = slot_values(self.store_np, self.slots)
        change, where = 0.0, ""
        for n in range(1, self.spec.max_iterations + 1):
            if n > 1:
                try:
                    self.states.restore()
                except StateFailure as f:
                    raise StepFailure(f.inst, f.function, t, f.status, k) from None
                newest = slot_values(self.store_np, self.slots)
                for t_, s in self.store_np.items():
                    s[:] = start[t_]
                for t_, idx in self.slots.items():
                    self.store_np[t_][idx] = newest[t_]
                used = newest
            self.step(seq, t, h, t_end, k, log, strings)
            self.passes += 1
            change, where = loop_change(self.store_np, self.slots, used)
            if change <= self.spec.tolerance:
                return
        raise StepFailure("", "experiment.iterate", t, ERROR, k, not_converged(self.spec, t, change, where))

    def release(self) -> None:
        self.states.release()


def not_converged(spec, t: float, change: float, store: str) -> str:
    return (f"experiment.iterate: the algebraic loops' values did not converge at t = {t:.9g} s within "
            f"max_iterations = {spec.max_iterations} passes (the largest change of a {store} output closing a loop "
            f"was {change:.3g} relative, above the tolerance {spec.tolerance:g}): the loop's gain may be 1 or more, "
            "where a fixed-point iteration diverges")


def _strings(call, rt: LoadedInstance, t: float, k: int) -> None:
    try:
        call(rt.position)
    except StringFailure as f:
        raise StepFailure(rt.name, f.function, t, f.status, k) from None


def _check_finite(real, t: float, k: int) -> None:
    if real is not None and not np.isfinite(real).all():
        raise _NonFinite(t, k, int(np.flatnonzero(~np.isfinite(real))[0]))


def _loop(step: StepFunction, seq: list[LoadedInstance], lay: Layout, s: LoopSettings) -> int:
    """The steps: `step` exchanges and steps every instance due once (plan_step, or an Iteration around it)."""
    rec = [(lay.records[t], lay.store_np[t]) for t in lay.active_types]
    feed, strings, real, log, t0, h = lay.feed or None, lay.strings, s.real, s.log, s.start_time, s.step
    zeros = np.zeros_like(real) if real is not None else None
    countdown = s.every
    k = 0
    try:  # Ctrl-C: the rows 0 .. k - 1 are complete
        for k in range(1, s.n_steps + 1):
            t = t0 + (k - 1) * h
            if feed is not None:  # the input tables' values at t, into their store slots
                for store, slots, rows in feed:
                    store[slots] = rows[k - 1]
            step(seq, t, h, t0 + k * h, k, log, strings)
            _end_of_step(k, t0 + k * h, rec, strings, real, zeros, s.pacer)
            countdown -= 1
            if not countdown:
                countdown = s.every
                if s.progress is not None:
                    s.progress(k / s.n_steps)
    except KeyboardInterrupt:
        raise _Interrupted(k - 1, t0 + (k - 1) * h) from None
    return s.n_steps


def _check_step(status: int, log: FmuLog, rt: LoadedInstance, t: float, k: int, ended: "_Terminated | None"):
    """_check of a DoStep status; an instance's request to end the run is returned (the first one kept), not
    raised, so that the step goes on for the others."""
    try:
        _check(status, log, rt, "DoStep", t, k)
    except _Terminated as end:
        return ended or end
    return ended


def _push(rt: LoadedInstance, t: float, k: int, log: FmuLog, strings) -> None:
    """The instance's inputs at time t, gathered from the stores (one take per batch) and set."""
    for fn, c, vr, n, buf, src, idx, view in rt.pushes:
        _take(src, idx, out=view)
        st = fn(c, vr, n, buf)
        if st:
            _check(st, log, rt, fn.__name__, t, k)
    if strings is not None:
        _strings(strings.push, rt, t, k)


def _fetch(rt: LoadedInstance, t: float, k: int, log: FmuLog, strings) -> None:
    """The instance's outputs at the end of its step (time t), read into the stores."""
    for fn, c, vr, n, buf in rt.fetches:
        st = fn(c, vr, n, buf)
        if st:
            _check(st, log, rt, fn.__name__, t, k)
    if strings is not None:
        _strings(strings.fetch, rt, t, k)


_take = np.take


def _end_of_step(k: int, t: float, rec, strings, real, zeros, pacer) -> None:
    """What both algorithms do once step k has ended at time t: record the row, check that it is finite,
    keep the real-time pace."""
    for r, s in rec:
        r[k] = s
    if strings is not None:
        strings.record(k)
    if real is not None and real.dot(zeros) != 0.0:  # NaN iff a value is NaN or Inf (0 * Inf = NaN)
        _check_finite(real, t, k)
    if pacer is not None:
        pacer(t)


def _check(status: int, log: FmuLog, rt: LoadedInstance, function: str, t: float, k: int) -> None:
    """Off the fast path: a warning is logged, an FMU's request to end the run ends it (the row of the
    step is recorded), anything worse stops the run."""
    if function == "DoStep":  # a Model Exchange instance names the call its step failed in
        function = getattr(rt, "failed_call", "") or f"{rt.prefix}DoStep"
        if status == TERMINATED or (status == DISCARD and rt.terminated()):
            raise _Terminated(rt, t, k)
    if status == WARNING:
        log.warn(rt.name, f"{function} returned {rt.prefix}Warning at t = {t:.9g} s")
        return
    raise StepFailure(rt.name, function, t, status, k)
