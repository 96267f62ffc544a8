"""Run vsj_cosim.master with its stepping loop replaced by the compiled one (vsj_cosim.fastloop).

Used by the benchmark until master.run_scenario has its own switch for the compiled loop: the
master still reads, extracts, loads, instantiates and initializes (its own code, unchanged); only
_loop_gauss_seidel / _loop_jacobi are swapped for a function that rebuilds the connection and
record tables from the master's prebuilt buffers and hands them to fastloop.run_plan.
"""
from __future__ import annotations

import contextlib
import ctypes
from typing import Iterator

import numpy as np

from vsj_cosim import master
from vsj_cosim.fastloop import LoopError, run_plan

_GET_TYPES = {"fmi2GetReal": "Real", "fmi2GetInteger": "Integer", "fmi2GetBoolean": "Boolean"}
_SET_TYPES = {"fmi2SetReal": "Real", "fmi2SetInteger": "Integer", "fmi2SetBoolean": "Boolean"}


def _tables(seq, store_np, types):
    """(connections, record) for run_plan; record = every store slot, in store order per type."""
    index = {id(rt): i for i, rt in enumerate(seq)}
    owner: dict[tuple[str, int], tuple[int, int]] = {}  # (type, store slot) -> (instance, vr)
    for rt in seq:
        for fn, _c, vr, n, buf in rt.getters:
            typ = _GET_TYPES[fn.__name__]
            base = store_np[typ].ctypes.data
            offset = (ctypes.addressof(buf) - base) // ctypes.sizeof(buf._type_)
            for j in range(n):
                owner[typ, offset + j] = (index[id(rt)], vr[j])
    conns = []
    for rt in seq:
        for fn, _c, vr, n, _buf, _src, idx, _view in rt.setters:
            typ = _SET_TYPES[fn.__name__]
            for j in range(n):
                src_inst, src_vr = owner[typ, int(idx[j])]
                conns.append((src_inst, src_vr, index[id(rt)], vr[j], typ))
    record = [(owner[typ, slot][0], owner[typ, slot][1], typ) for typ in types for slot in range(len(store_np[typ]))
              if (typ, slot) in owner]
    return conns, record


def _fill(records, types, values: np.ndarray) -> None:
    """Copy rows 1.. of run_plan's values into the master's per-type record arrays."""
    col, rows = 0, values.shape[0]
    for typ in types:
        width = records[typ].shape[1]
        block = values[1:, col:col + width]
        records[typ][1:rows] = block if typ == "Real" else block.astype(records[typ].dtype)
        col += width


def _compiled_loop(algorithm: str):
    def loop(seq, records, store_np, types, n_steps, t0, h, progress, every, logger) -> int:
        conns, record = _tables(seq, store_np, types)
        try:
            res = run_plan([rt.slave for rt in seq], conns, list(range(len(seq))), algorithm=algorithm,
                           start_time=t0, step=h, n_steps=n_steps, record=record)
        except LoopError as err:
            _fill(records, types, err.values)
            raise master._StepFailure(seq[err.instance].name, err.function, err.time, err.status,
                                      err.steps_done + 1) from None
        _fill(records, types, res.values)
        if progress is not None:
            progress(1.0)
        return n_steps

    return loop


@contextlib.contextmanager
def compiled_master() -> Iterator[None]:
    """Within the block, master.run_scenario steps with the compiled loop."""
    saved = master._loop_gauss_seidel, master._loop_jacobi
    master._loop_gauss_seidel, master._loop_jacobi = _compiled_loop("gauss-seidel"), _compiled_loop("jacobi")
    try:
        yield
    finally:
        master._loop_gauss_seidel, master._loop_jacobi = saved
