"""Pure-Python stepping loop: the debugging twin of fastloop.c, making the same fmi2 calls in the
same order (through fmpy's FMU2Slave.fmi2* methods, so fmpy's fmiCallLogger sees every call)."""
from __future__ import annotations

import ctypes
from typing import Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from .plan import CompiledPlan, LoopError, check_arguments, compile_plan

_C_TYPES = (ctypes.c_double, ctypes.c_int, ctypes.c_int)
_GET = ("fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean")
_SET = ("fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean")


def run_plan_python(slaves: Sequence, connections, order, *, algorithm: str = "gauss-seidel", start_time: float,
                    step: float, n_steps: int, record, out: np.ndarray | None = None):
    """Same signature, semantics and result as vsj_cosim.fastloop.run_plan (see its docstring)."""
    from . import LoopResult, _output_array  # noqa: PLC0415 - avoid an import cycle

    conns, order, alg, rec = check_arguments(len(slaves), connections, order, algorithm, step, n_steps, record)
    plan: CompiledPlan = compile_plan(conns, order, rec)
    values = _output_array(out, n_steps, len(rec))
    store = [(_C_TYPES[t] * max(1, plan.sizes[t]))() for t in range(3)]
    fetches, pushes = [], []
    for per_fetch, per_push in zip(plan.fetch, plan.push):
        fetches.append([(getattr(slaves[b.inst], _GET[b.type]), slaves[b.inst].component,
                         (ctypes.c_uint * len(b.vrs))(*b.vrs), len(b.vrs),
                         (_C_TYPES[b.type] * len(b.vrs)).from_buffer(store[b.type],
                                                                   b.offset * ctypes.sizeof(_C_TYPES[b.type])),
                         b.inst, _GET[b.type]) for b in per_fetch])
        pushes.append([(getattr(slaves[b.inst], _SET[b.type]), slaves[b.inst].component,
                        (ctypes.c_uint * len(b.vrs))(*b.vrs), len(b.vrs), (_C_TYPES[b.type] * len(b.vrs))(),
                        b.inst, _SET[b.type], store[b.type], b.src) for b in per_push])
    steppers = [(slaves[i].fmi2DoStep, slaves[i].component, i) for i in order]
    columns = plan.columns
    state = {"warnings": 0, "inst": -1, "function": "", "t": float(start_time)}
    steps_done = 0

    def fetch(oi: int, t: float) -> None:
        for fn, c, vr, n, buf, inst, name in fetches[oi]:
            state.update(inst=inst, function=name, t=t)
            if fn(c, vr, n, buf) == 1:
                state["warnings"] += 1

    def push(oi: int, t: float) -> None:
        for fn, c, vr, n, buf, inst, name, src, idx in pushes[oi]:
            for j, i in enumerate(idx):
                buf[j] = src[i]
            state.update(inst=inst, function=name, t=t)
            if fn(c, vr, n, buf) == 1:
                state["warnings"] += 1

    def do_step(oi: int, t: float) -> None:
        fn, c, inst = steppers[oi]
        state.update(inst=inst, function="fmi2DoStep", t=t)
        if fn(c, t, step, 1) == 1:
            state["warnings"] += 1

    def record_row(row: np.ndarray) -> None:
        for col, (typ, idx) in enumerate(columns):
            row[col] = float(store[typ][idx])

    n = len(order)
    try:
        for oi in range(n):
            fetch(oi, start_time)
        record_row(values[0])
        for k in range(n_steps):
            t, t_next = start_time + k * step, start_time + (k + 1) * step
            if alg == 0:
                for oi in range(n):
                    push(oi, t)
                    do_step(oi, t)
                    fetch(oi, t_next)
            else:
                for oi in range(n):
                    push(oi, t)
                for oi in range(n):
                    do_step(oi, t)
                for oi in range(n):
                    fetch(oi, t_next)
            steps_done = k + 1
            record_row(values[k + 1])
    except FMICallException as exc:
        raise LoopError(state["inst"], state["t"], state["function"], int(exc.status), steps_done,
                        _time_axis(start_time, step, steps_done), values[: steps_done + 1].copy(),
                        state["warnings"]) from None
    return LoopResult(time=_time_axis(start_time, step, n_steps), values=values, n_warnings=state["warnings"])


def _time_axis(start_time: float, step: float, n_steps: int) -> np.ndarray:
    """t_k = start_time + k * step, the same double the loops pass to fmi2DoStep."""
    return start_time + np.arange(n_steps + 1, dtype=np.float64) * step
