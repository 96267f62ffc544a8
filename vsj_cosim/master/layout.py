"""Where a run keeps the values it exchanges and records, and each instance's per-step calls, for the
Python stepper: the arrays behind plan.compile_plan's layout (one store per stepped type, each
instance's fetched values contiguous in stepping order), the record arrays (every store row of every
step), and the fmi2Get/fmi2Set calls on ctypes arrays that point into the store."""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, NamedTuple

import numpy as np

from ..fmi.fmpy_adapter import function
from ..fmi.types import FMI3_KINDS, INT_STORE_RANGE, KINDS, STEPPED, STORAGE, WARNING
from ..system.scenario import Scenario
from .plan import (CompiledPlan, _type_code, check_arguments, compile_plan, input_tables, numeric_record,
                   scenario_tables)
from .strings import StringExchange

if TYPE_CHECKING:
    from ..fmi.slaves import LoadedInstance


class PushCall(NamedTuple):
    """One set call of an instance's inputs: fn(c, vr, n, buf) after the values are gathered from the store
    (np.take(store, idx, out=view); view is buf as an array)."""
    fn: Callable[..., int]
    c: Any
    vr: ctypes.Array
    n: int
    buf: ctypes.Array
    store: np.ndarray
    idx: np.ndarray
    view: np.ndarray


class FetchCall(NamedTuple):
    """One get call of an instance's outputs, fn(c, vr, n, buf), buf a slice of the store."""
    fn: Callable[..., int]
    c: Any
    vr: ctypes.Array
    n: int
    buf: ctypes.Array


def step_ratios(scenario: Scenario, order: list[str]) -> list[int]:
    """Per order position, the instance's step ratio ([instances.X] step_ratio; 1 if not given)."""
    return [getattr(scenario.system.instances[name], "step_ratio", 1) or 1 for name in order]


@dataclass
class Layout:
    """The plan's store as arrays: store[type] (ctypes) and store_np[type] share their memory."""
    plan: CompiledPlan
    column: dict[str, tuple[str, int]]            # "inst.var" -> (type, index in the store)
    store: dict[str, ctypes.Array]
    store_np: dict[str, np.ndarray]
    records: dict[str, np.ndarray]                # type -> (rows, store size): every row for the Python
                                                  #   stepper, row 0 only for the compiled one
    active_types: list[str]
    table: list = None                            # input-table columns (slave index, vr, kind name)
    table_init: np.ndarray = None                 # (m,) values set in initialization mode
    table_rows: np.ndarray = None                 # (n_steps, m) values set before each step
    feed: list = None                             # Python stepper: (store_np, slots, rows) per store type
    strings: StringExchange | None = None         # String connections and records, if any
    numeric_column: dict[str, int] = None         # "inst.var" -> its column in `numeric` (scenario.experiment.record order)
    numeric: np.ndarray | None = None             # the compiled loop's record (rows, numeric_record columns),
                                                  #   read in place: no per-type copy of a long run

    def recorded(self, ref: str, rows: slice | np.ndarray) -> np.ndarray:
        """The recorded values of `ref` at `rows`, in its type's dtype (a view where no cast is needed)."""
        t, j = self.column[ref]
        col = self.records[t][rows, j] if self.numeric is None else self.numeric[rows, self.numeric_column[ref]]
        if t == "Boolean":
            return col.astype(bool)
        return col.astype(self.records[t].dtype, copy=False)

    def output_slot(self, position: int, vr: int, kind: str) -> tuple[str, int]:
        """(store type, index) where the fetches keep output `vr` (of kind `kind`) of the instance at `position`
        of the stepping order; KeyError if no connection or record fetches it."""
        for b in self.plan.fetch[position]:
            if KINDS[b.kind] == kind and vr in b.vrs:
                return STEPPED[b.type], b.offset + b.vrs.index(vr)
        raise KeyError((position, vr, kind))

    def set_table_row(self, values: np.ndarray) -> None:
        """Write one row of input-table values into their store slots (before initialization)."""
        for j, (store, idx) in enumerate(self.plan.table_slots):
            self.store_np[STEPPED[store]][idx] = values[j]


def plan_layout(scenario: Scenario, order: list[str], every_row: bool = True) -> Layout:
    """The store and record arrays of the scenario's plan (slave index = position in `order`).
    every_row=False (the compiled stepper, which records into its own array): row 0 only."""
    conns, rec = scenario_tables(scenario, order)
    conns, order_idx, _alg, rec = check_arguments(len(order), conns, range(len(order)), scenario.experiment.algorithm,
                                                  scenario.experiment.step, scenario.experiment.n_steps, rec)
    table, init, rows = input_tables(scenario, order)
    plan = compile_plan(conns, order_idx, rec, [(i, vr, _type_code(k, "input table")) for i, vr, k in table],
                        scenario.experiment.algorithm, step_ratios(scenario, order))
    size = dict(zip(STEPPED, plan.sizes))
    column = {ref: (STEPPED[typ], idx) for ref, (typ, idx) in zip(numeric_record(scenario), plan.columns)}
    store = {t: (STORAGE[t][0] * max(size[t], 1))() for t in STEPPED}
    store_np = {t: np.ctypeslib.as_array(store[t]) for t in STEPPED}
    feed = []
    for code, t in enumerate(STEPPED):
        cols = [j for j, (st, _i) in enumerate(plan.table_slots) if st == code]
        if cols:
            slots = np.array([plan.table_slots[j][1] for j in cols], dtype=np.intp)
            feed.append((store_np[t], slots, rows[:, cols].astype(np.dtype(STORAGE[t][0]))))
    n_rows = scenario.experiment.n_steps + 1 if every_row else 1
    return Layout(plan, column, store, store_np,
                  {t: np.zeros((n_rows, size[t]), dtype=np.dtype(STORAGE[t][0])) for t in STEPPED},
                  [t for t in STEPPED if size[t]], table, init, rows, feed,
                  strings if (strings := StringExchange(scenario, order)).active else None,
                  {ref: j for j, ref in enumerate(numeric_record(scenario))})


def prebuild_calls(rt: LoadedInstance, position: int, lay: Layout) -> None:
    """The per-step calls of the instance at `position` in the stepping order: one get call per fetch
    batch (into its slice of the store), one set call per push batch (gathered from the store). Each is
    called fn(c, vr, n, buf) whatever the FMI version (fmi3_get / fmi3_set adapt the FMI 3.0 calls)."""
    for b in lay.plan.fetch[position]:
        t = STEPPED[b.type]
        ctype, get_name, _set_name = STORAGE[t]
        vr = (ctypes.c_uint * len(b.vrs))(*b.vrs)
        buf = (ctype * len(b.vrs)).from_buffer(lay.store[t], b.offset * ctypes.sizeof(ctype))
        fn = (function(rt.slave, get_name) if rt.fmi_version == 2 else fmi3_get(rt, KINDS[b.kind], len(b.vrs))
              if rt.fmi_version == 3 else fmi1_call(rt, "Get", t))
        rt.fetches.append(FetchCall(fn, rt.c, vr, len(b.vrs), buf))
    for b in lay.plan.push[position]:
        t = STEPPED[b.type]
        ctype, _get_name, set_name = STORAGE[t]
        vr = (ctypes.c_uint * len(b.vrs))(*b.vrs)
        buf = (ctype * len(b.vrs))()
        fn = (function(rt.slave, set_name) if rt.fmi_version == 2 else fmi3_set(rt, KINDS[b.kind], len(b.vrs))
              if rt.fmi_version == 3 else fmi1_call(rt, "Set", t))
        rt.pushes.append(PushCall(fn, rt.c, vr, len(b.vrs), buf, lay.store_np[t], np.array(b.src, dtype=np.intp),
                                  np.ctypeslib.as_array(buf)))


# The int store's range: FMI 3.0 integers outside it (UInt32, Int64, UInt64) stop the run, as in fastloop.c.
INT_MIN, INT_MAX = INT_STORE_RANGE
RANGE_ERROR = 3  # reported as fmi3Error of the get call, as fastloop.c does


def int_store_overflow(rt: LoadedInstance, fn_name: str, t: float) -> str | None:
    """Why an fmi3GetUInt32/Int64/UInt64 of the stepping plan failed when the FMU returned a valid value outside
    the master's int store (fmi3_get here and fastloop.c report that as the call's fmi3Error): the values are
    fetched again (into a buffer of their own) and the first one out of range is named; None if none is (the FMU
    itself failed)."""
    kind = fn_name[len("fmi3Get"):] if fn_name.startswith("fmi3Get") else ""
    if rt.fmi_version != 3 or kind not in ("UInt32", "Int64", "UInt64"):
        return None
    ctype = FMI3_KINDS[kind][0]
    f3 = function(rt.slave, fn_name)
    for fn, c, vr, n, _buf in rt.fetches:
        native = (ctype * n)()
        if fn.__name__ != fn_name or f3(c, vr, n, native, n) > WARNING:
            continue
        for ref, value in zip(vr, native):
            if not INT_MIN <= value <= INT_MAX:
                var = next((v.name for v in rt.variables.values() if v.vr == ref and v.type == kind),
                           f"valueReference {ref}")
                return (f"instance '{rt.name}': {var} = {value} ({kind}, from {fn_name} at t = {t:.9g} s) is a valid "
                        f"FMI 3.0 value, but beyond the master's limit: it carries integers as 32-bit C ints "
                        f"[{INT_MIN}, {INT_MAX}]; do not record or connect {var} while it can leave that range")
    return None


def fmi1_call(rt: LoadedInstance, direction: str, t: str):
    """fn(c, vr, n, buf) for an FMI 1.0 instance: fmi1Get/SetReal and -Integer take the store's own types;
    fmi1Boolean is a char, so Booleans pass through a native buffer."""
    f1 = function(rt.slave, f"fmi1{direction}{t}")
    if t != "Boolean":
        return f1
    as_chars = ctypes.POINTER(ctypes.c_char)

    def call(c, vr, n_, buf):
        native = (ctypes.c_int8 * n_)()
        if direction == "Set":
            native[:] = [1 if v else 0 for v in buf]
        st = f1(c, vr, n_, ctypes.cast(native, as_chars))
        if direction == "Get":
            buf[:] = [1 if v else 0 for v in native]
        return st
    call.__name__ = f"fmi1{direction}Boolean"
    return call


def fmi3_get(rt: LoadedInstance, kind: str, n: int):
    """fn(c, vr, n, buf): fmi3Get<kind> into a native buffer, then into the store's slice `buf`."""
    ctype, name = FMI3_KINDS[kind]
    f3 = function(rt.slave, f"fmi3Get{name}")
    if kind == "Real":  # Float64 is the store's own type: straight into it
        def get(c, vr, n_, buf):
            return f3(c, vr, n_, buf, n_)
    else:
        native = (ctype * n)()
        check = kind in ("UInt32", "Int64", "UInt64")

        def get(c, vr, n_, buf):
            st = f3(c, vr, n_, native, n_)
            values = native[:]
            if check and any(v < INT_MIN or v > INT_MAX for v in values):
                return RANGE_ERROR
            buf[:] = [int(v) for v in values] if kind != "Float32" else values
            return st
    get.__name__ = f"fmi3Get{name}"
    return get


def fmi3_set(rt: LoadedInstance, kind: str, n: int):
    """fn(c, vr, n, buf): the store's values in `buf` converted to the native type, then fmi3Set<kind>."""
    ctype, name = FMI3_KINDS[kind]
    f3 = function(rt.slave, f"fmi3Set{name}")
    if kind == "Real":
        def set_(c, vr, n_, buf):
            return f3(c, vr, n_, buf, n_)
    else:
        native = (ctype * n)()

        def set_(c, vr, n_, buf):
            native[:] = [bool(v) for v in buf] if kind == "Boolean" else buf[:]
            return f3(c, vr, n_, native, n_)
    set_.__name__ = f"fmi3Set{name}"
    return set_
