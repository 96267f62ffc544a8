"""The pure-Python backend (engine "python", for debugging): the plan's fetch and push batches
(vsj_cosim.master.layout) as ctypes calls on prebuilt arrays plus one numpy take (with out=) per push
batch. It makes the same fmi2 calls, in the same order and with the same arguments, as the compiled
backend (vsj_cosim.master.fastloop), which runs the same plan."""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..fmi.log import FmuLog
from ..fmi.types import WARNING
from ..system.scenario import Scenario
from ..fmi.slaves import LoadedInstance
from .layout import Layout


class StepFailure(Exception):
    """An fmi2 call in the stepping loop returned worse than fmi2Warning; k is the step it failed in."""

    def __init__(self, inst: str, function: str, time: float, status: int, k: int):
        self.inst, self.function, self.time, self.status, self.k = inst, function, time, status, k


def run_python(scenario: Scenario, seq: list[LoadedInstance], lay: Layout,
               progress: Callable[[float], None] | None, log: FmuLog) -> int:
    """Step every instance scenario.n_steps times into lay.records; returns the number of steps done.
    Raises StepFailure."""
    n_steps = scenario.n_steps
    loop = _loop_jacobi if scenario.algorithm == "jacobi" else _loop_gauss_seidel
    return loop(seq, lay.records, lay.store_np, lay.active_types, n_steps, scenario.start_time, scenario.step,
                progress, max(1, n_steps // 100), log)


# Two flat loops on purpose: one loop over groups of instances (one group per instance for Gauss-Seidel,
# one of all for Jacobi) makes the same calls but measured about 3 % slower per step (4 instances).
def _loop_gauss_seidel(seq, records, store_np, types, n_steps, t0, h, progress, every, log) -> int:
    take = np.take
    rec = [(records[t], store_np[t]) for t in types]
    countdown = every
    for k in range(1, n_steps + 1):
        t = t0 + (k - 1) * h
        for rt in seq:
            for fn, c, vr, n, buf, src, idx, view in rt.pushes:
                take(src, idx, out=view)
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, log, rt, fn.__name__, t, k)
            st = rt.do_step(rt.c, t, h, 1)
            if st:
                _check(st, log, rt, "fmi2DoStep", t, k)
            for fn, c, vr, n, buf in rt.fetches:
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, log, rt, fn.__name__, t0 + k * h, k)
        for r, s in rec:
            r[k] = s
        countdown -= 1
        if not countdown:
            countdown = every
            if progress is not None:
                progress(k / n_steps)
    return n_steps


def _loop_jacobi(seq, records, store_np, types, n_steps, t0, h, progress, every, log) -> int:
    take = np.take
    rec = [(records[t], store_np[t]) for t in types]
    countdown = every
    for k in range(1, n_steps + 1):
        t = t0 + (k - 1) * h
        for rt in seq:  # every instance reads the outputs of t before anyone steps
            for fn, c, vr, n, buf, src, idx, view in rt.pushes:
                take(src, idx, out=view)
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, log, rt, fn.__name__, t, k)
        for rt in seq:
            st = rt.do_step(rt.c, t, h, 1)
            if st:
                _check(st, log, rt, "fmi2DoStep", t, k)
        for rt in seq:
            for fn, c, vr, n, buf in rt.fetches:
                st = fn(c, vr, n, buf)
                if st:
                    _check(st, log, rt, fn.__name__, t0 + k * h, k)
        for r, s in rec:
            r[k] = s
        countdown -= 1
        if not countdown:
            countdown = every
            if progress is not None:
                progress(k / n_steps)
    return n_steps


def _check(status: int, log: FmuLog, rt: LoadedInstance, function: str, t: float, k: int) -> None:
    """Off the fast path: fmi2Warning is logged, anything worse stops the run."""
    if status == WARNING:
        log.warn(rt.name, f"{function} returned fmi2Warning at t = {t:.9g} s")
        return
    raise StepFailure(rt.name, function, t, status, k)
