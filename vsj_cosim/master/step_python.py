"""The pure-Python backend (engine "python", for debugging): the plan's fetch and push batches
(vsj_cosim.master.layout) as ctypes calls on prebuilt arrays plus one numpy take (with out=) per push
batch. It makes the same fmi2 calls, in the same order and with the same arguments, as the compiled
backend (vsj_cosim.master.fastloop), which runs the same plan."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..fmi.log import FmuLog
from ..fmi.slaves import TERMINATED, LoadedInstance
from ..fmi.types import DISCARD, WARNING
from ..system.scenario import Scenario
from .layout import Layout
from .pacing import Pacer
from .strings import StringFailure


class StepFailure(Exception):
    """An FMI call in the stepping loop returned worse than fmi2Warning; k is the step it failed in."""

    def __init__(self, inst: str, function: str, time: float, status: int, k: int):
        self.inst, self.function, self.time, self.status, self.k = inst, function, time, status, k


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


class _Terminated(Exception):
    def __init__(self, rt: LoadedInstance, time: float, k: int):
        self.rt, self.time, self.k = rt, time, k


class _Interrupted(Exception):
    def __init__(self, k: int, time: float):
        self.k, self.time = k, time


class _NonFinite(Exception):
    def __init__(self, time: float, k: int, index: int):
        self.time, self.k, self.index = time, k, index


def run_python(scenario: Scenario, seq: list[LoadedInstance], lay: Layout,
               progress: Callable[[float], None] | None, log: FmuLog) -> LoopEnd:
    """Step every instance scenario.n_steps times into lay.records. Raises StepFailure."""
    n_steps = scenario.n_steps
    step = _jacobi if scenario.algorithm == "jacobi" else _gauss_seidel
    real = lay.store_np["Real"] if scenario.on_nonfinite == "stop" and "Real" in lay.active_types else None
    pacer = Pacer(scenario.real_time, scenario.start_time) if scenario.real_time else None
    try:
        _check_finite(real, scenario.start_time, 0)
        steps = _loop(step, seq, lay.records, lay.store_np, lay.active_types, n_steps, scenario.start_time,
                      scenario.step, progress, max(1, n_steps // 100), log, real, lay.feed or None, lay.strings,
                      pacer)
    except _Terminated as end:
        for fn, c, vr, n, buf in end.rt.fetches:  # the values the FMU ended with, as the C loop records them
            st = fn(c, vr, n, buf)
            if st > WARNING:
                raise StepFailure(end.rt.name, fn.__name__, end.time + scenario.step, st, end.k) from None
        if lay.strings is not None:
            _strings(lay.strings.fetch, end.rt, end.time + scenario.step, end.k)
        for t in lay.active_types:
            lay.records[t][end.k] = lay.store_np[t]
        if lay.strings is not None:
            lay.strings.record(end.k)
        return LoopEnd(end.k, "terminated", end.rt.name, end.time)
    except _NonFinite as bad:
        return LoopEnd(bad.k, "nonfinite", time=bad.time, store_index=bad.index)
    except _Interrupted as stop:
        return LoopEnd(max(stop.k, 0), "interrupted", time=stop.time)
    return LoopEnd(steps, pacing=pacer.report() if pacer is not None else None)


def _strings(call, rt: LoadedInstance, t: float, k: int) -> None:
    try:
        call(rt.position)
    except StringFailure as f:
        raise StepFailure(rt.name, f.function, t, f.status, k) from None


def _check_finite(real, t: float, k: int) -> None:
    if real is not None and not np.isfinite(real).all():
        raise _NonFinite(t, k, int(np.flatnonzero(~np.isfinite(real))[0]))


def _loop(step, seq, records, store_np, types, n_steps, t0, h, progress, every, log, real, feed, strings,
          pacer) -> int:
    """The steps of both algorithms: step (_gauss_seidel or _jacobi) exchanges and steps every instance once."""
    rec = [(records[t], store_np[t]) for t in types]
    zeros = np.zeros_like(real) if real is not None else None
    countdown = every
    k = 0
    try:  # Ctrl-C: the rows 0 .. k - 1 are complete
        for k in range(1, n_steps + 1):
            t = t0 + (k - 1) * h
            if feed is not None:  # the input tables' values at t, into their store slots
                for s, slots, rows in feed:
                    s[slots] = rows[k - 1]
            step(seq, t, h, t0 + k * h, k, log, strings)
            _end_of_step(k, t0 + k * h, rec, strings, real, zeros, pacer)
            countdown -= 1
            if not countdown:
                countdown = every
                if progress is not None:
                    progress(k / n_steps)
    except KeyboardInterrupt:
        raise _Interrupted(k - 1, t0 + (k - 1) * h) from None
    return n_steps


# One push and one fetch helper for both algorithms: the two calls an instance and step cost about 3 % of the
# Python loop's time against the blocks written out in each loop (paper_sine, 4 instances, 2 s, both algorithms).
def _gauss_seidel(seq, t, h, t_end, k, log, strings) -> None:
    for rt in seq:  # each instance reads what the ones before it have just computed
        _push(rt, t, k, log, strings)
        st = rt.do_step(rt.c, t, h, 1)
        if st:
            _check(st, log, rt, "DoStep", t, k)
        _fetch(rt, t_end, k, log, strings)


def _jacobi(seq, t, h, t_end, k, log, strings) -> None:
    for rt in seq:  # every instance reads the outputs of t before anyone steps
        _push(rt, t, k, log, strings)
    for rt in seq:
        st = rt.do_step(rt.c, t, h, 1)
        if st:
            _check(st, log, rt, "DoStep", t, k)
    for rt in seq:
        _fetch(rt, t_end, k, log, strings)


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
