"""Where a run keeps the values it exchanges and records: one shared store per FMI base type (each
instance's fetched values contiguous, in stepping order), the record arrays, and each instance's
per-step get/set calls on ctypes arrays that point into the store."""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .scenario import Scenario

if TYPE_CHECKING:
    from .slaves import LoadedInstance

# FMI base type -> (ctypes element, numpy dtype, fmpy get/set function names). Enumeration is an Integer.
TYPES = {
    "Real": (ctypes.c_double, np.float64, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (ctypes.c_int, np.int32, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (ctypes.c_int, np.int32, "fmi2GetBoolean", "fmi2SetBoolean"),
}
BASE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}


@dataclass
class Layout:
    """Where every fetched value lives: one shared store per type, each instance's values contiguous."""
    fetch: dict[str, dict[str, list[str]]]        # instance -> type -> variables fetched after each step
    offsets: dict[str, dict[str, int]]            # type -> instance -> first index in the store
    column: dict[str, tuple[str, int]]            # "inst.var" -> (type, index in the store)
    store: dict[str, ctypes.Array]
    store_np: dict[str, np.ndarray]
    records: dict[str, np.ndarray]                # type -> (n_steps + 1, store size)
    active_types: list[str]


def plan_layout(scenario: Scenario, order: list[str]) -> Layout:
    """The store and record arrays for the connection sources and recorded variables, in stepping order."""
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
    return Layout(fetch, offsets, column, store, {t: np.ctypeslib.as_array(store[t]) for t in TYPES},
                  {t: np.zeros((scenario.n_steps + 1, size[t]), dtype=TYPES[t][1]) for t in TYPES},
                  [t for t in TYPES if size[t]])


def prebuild_calls(rt: LoadedInstance, scenario: Scenario, lay: Layout) -> None:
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
