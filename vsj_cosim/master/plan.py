"""The stepping plan, built once, here, for both steppers: the store layout, the fetch and push batches and the
operations of a communication step.

compile_plan groups the exchanged and recorded values into fmi2Get/fmi2Set batches over one value store
per type, and takes the operations of one communication step from an algorithm (vsj_cosim.master.algorithms).
The Python stepper (step_python, through layout.py) and the compiled one (fastloop.c, handed the plan's tables
by fastloop/__init__.py) execute exactly this plan, so both make the same fmi2 calls in the same order and
record the same values bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..fmi.types import KIND_STORE, KINDS, status_name
from ..fmi.types import STEPPED as TYPE_NAMES
from .algorithms import algorithm as algorithm_named
from .ops import Operation

# (src index, src vr, dst index, dst vr, kind): the kind of both ends ("Real", ..., see fmi.types.KINDS),
# or a pair (source kind, destination kind) when they differ (an FMI 3.0 Int64 Enumeration into an FMI 2.0
# Integer); both kinds must share a store.
Connection = tuple[int, int, int, int, "str | tuple[str, str]"]
RecordEntry = tuple[int, int, str]  # (instance index, vr, kind)
N_KINDS = len(KINDS)


class LoopError(RuntimeError):
    """An FMU call returned fmi2Discard, fmi2Error or fmi2Fatal: the run stopped there.

    instance: index of the failing slave; time: communication point of the call; function: e.g.
    "fmi2DoStep"; status: its fmi2Status; steps_done: completed steps; time_values / values: the
    rows recorded up to and including steps_done (copies)."""

    def __init__(self, instance: int, time: float, function: str, status: int, steps_done: int, time_values,
                 values, n_warnings: int = 0):
        super().__init__(f"{function} of instance {instance} returned {status_name(status)} "
                         f"at t = {time!r} s after {steps_done} completed steps")
        self.instance, self.time, self.function, self.status = instance, time, function, status
        self.steps_done, self.time_values, self.values, self.n_warnings = steps_done, time_values, values, n_warnings


@dataclass
class Batch:
    """One get call (fetch into store[store][offset:]) or set call (push, values from store[store][src]) of
    one kind (fmi.types.KINDS: fmi2GetReal / fmi3GetFloat64 for "Real", fmi3GetInt64 for "Int64", ...)."""
    inst: int
    kind: int
    vrs: list[int] = field(default_factory=list)
    offset: int = 0
    src: list[int] = field(default_factory=list)

    @property
    def type(self) -> int:
        """The store (position in STEPPED) the batch's values are kept in."""
        return KIND_STORE[self.kind]


@dataclass
class CompiledPlan:
    fetch: list[list[Batch]]  # per order position, the non-empty batches in type order
    push: list[list[Batch]]
    sizes: list[int]  # store size per store type
    columns: list[tuple[int, int]]  # per record entry: (store type, store index)
    table_slots: list[tuple[int, int]] = field(default_factory=list)  # per input-table column: (store, index)
    ops: list[Operation] = field(default_factory=list)  # one communication step (vsj_cosim.master.ops)


def _type_code(name: str, where: str) -> int:
    """The kind code of a kind name; FMI 2.0 type names (Enumeration = Integer) are accepted."""
    name = {"Enumeration": "Integer"}.get(name, name)
    try:
        return KINDS.index(name)
    except ValueError:
        raise ValueError(f"{where}: type {name!r} must be one of {sorted(KINDS)}") from None


def check_arguments(n_instances: int, connections: Sequence[Connection], order: Sequence[int], algorithm: str,
                    step: float, n_steps: int, record: Sequence[RecordEntry]) -> tuple[list, list[int], str, list]:
    """Returns (connections with type codes, order, algorithm name, record with type codes)."""
    if n_instances <= 0:
        raise ValueError("run_plan: no slaves given")
    try:
        algorithm_named(algorithm)
    except ValueError as exc:
        raise ValueError(f"run_plan: {exc}") from None
    order = [int(i) for i in order]
    if sorted(order) != list(range(n_instances)):
        raise ValueError(f"run_plan: order {order} must list each of the {n_instances} slave indices once")
    if not (step > 0.0) or int(n_steps) != n_steps or n_steps < 0:
        raise ValueError(f"run_plan: step ({step}) must be > 0 and n_steps ({n_steps}) an integer >= 0")
    conns = []
    for i, (src, src_vr, dst, dst_vr, typ) in enumerate(connections):
        where = f"run_plan: connections[{i}]"
        if not (0 <= src < n_instances and 0 <= dst < n_instances):
            raise ValueError(f"{where}: instance index out of range 0..{n_instances - 1}")
        src_kind, dst_kind = (typ, typ) if isinstance(typ, str) else typ
        sk, dk = _type_code(src_kind, where), _type_code(dst_kind, where)
        if KIND_STORE[sk] != KIND_STORE[dk]:
            raise ValueError(f"{where}: kinds {src_kind} and {dst_kind} are not exchanged through the same store")
        conns.append((int(src), int(src_vr), int(dst), int(dst_vr), sk, dk))
    rec = []
    for i, (inst, vr, typ) in enumerate(record):
        where = f"run_plan: record[{i}]"
        if not 0 <= inst < n_instances:
            raise ValueError(f"{where}: instance index out of range 0..{n_instances - 1}")
        rec.append((int(inst), int(vr), _type_code(typ, where)))
    return conns, order, algorithm, rec


def compile_plan(connections: list, order: list[int], record: list, table: Sequence = (),
                 algorithm: str = "gauss-seidel", ratios: Sequence[int] | None = None) -> CompiledPlan:
    """The store layout, batches and operations: per instance in order, one fetch batch per kind in kind order
    (an FMI 2.0 instance has the kinds Real, Integer and Boolean only, one batch per store as before the FMI 3.0
    kinds). `table`: the input-table columns (instance, vr, kind code), each a slot after the fetched values of
    its store, written before every step and pushed after the connections into the same instance.
    The operations are the algorithm's, with `ratios[p]` the step ratio of order position p (default 1)."""
    # Linear in connections + record + instances (issue 25: scanning every connection and record entry for each
    # instance and kind, and list.index per value, took 60 s for 1e5 recorded outputs): the wanted value
    # references of each (instance, kind) gathered in one pass, in the same order (connections first, then the
    # record, each as listed, first occurrence kept), and each one's position found in a dict.
    wanted: dict[tuple[int, int], dict[int, int]] = {}
    for c in connections:
        wanted.setdefault((c[0], c[4]), {}).setdefault(c[1], len(wanted[c[0], c[4]]))
    for r in record:
        wanted.setdefault((r[0], r[2]), {}).setdefault(r[1], len(wanted[r[0], r[2]]))
    sizes = [0, 0, 0]
    fetch: dict[tuple[int, int], Batch] = {}
    for inst in order:
        for kind in range(N_KINDS):
            store = KIND_STORE[kind]
            b = Batch(inst, kind, offset=sizes[store])
            b.vrs = list(wanted.get((inst, kind), ()))
            sizes[store] += len(b.vrs)
            fetch[inst, kind] = b

    def store_index(inst: int, kind: int, vr: int) -> int:
        return fetch[inst, kind].offset + wanted[inst, kind][vr]

    push: dict[tuple[int, int], Batch] = {(inst, k): Batch(inst, k) for inst in order for k in range(N_KINDS)}
    for src, src_vr, dst, dst_vr, src_kind, dst_kind in connections:
        push[dst, dst_kind].vrs.append(dst_vr)
        push[dst, dst_kind].src.append(store_index(src, src_kind, src_vr))
    slots = []
    for inst, vr, kind in table:
        store = KIND_STORE[kind]
        slots.append((store, sizes[store]))
        push[inst, kind].vrs.append(vr)
        push[inst, kind].src.append(sizes[store])
        sizes[store] += 1
    columns = [(KIND_STORE[k], store_index(inst, k, vr)) for inst, vr, k in record]
    ops = algorithm_named(algorithm).operations(list(ratios) if ratios is not None else [1] * len(order))
    return CompiledPlan(fetch=[[fetch[i, k] for k in range(N_KINDS) if fetch[i, k].vrs] for i in order],
                        push=[[push[i, k] for k in range(N_KINDS) if push[i, k].vrs] for i in order],
                        sizes=sizes, columns=columns, table_slots=slots, ops=ops)


def numeric_record(scenario) -> list[str]:
    """The recorded variables the numeric stores hold: every one but the Strings (vsj_cosim.master.strings)."""
    return [ref for ref in scenario.experiment.record
            if scenario.system.variables[ref.split(".", 1)[0]][ref.split(".", 1)[1]].type != "String"]


def scenario_tables(scenario, order: Sequence[str]) -> tuple[list[Connection], list[RecordEntry]]:
    """run_plan's connection and record tables for a vsj_cosim.system.scenario.Scenario, with slave index
    i = position of the instance in `order` (the master's stepping order); record columns follow
    scenario.experiment.record."""
    index = {name: i for i, name in enumerate(order)}
    var = scenario.system.variables
    conns: list[Connection] = []
    for c in scenario.system.connections:
        s, d = var[c.src_instance][c.src_variable], var[c.dst_instance][c.dst_variable]
        if s.type == "String":  # exchanged by vsj_cosim.master.strings
            continue
        conns.append((index[c.src_instance], s.vr, index[c.dst_instance], d.vr,
                      s.kind if s.kind == d.kind else (s.kind, d.kind)))
    record = []
    for ref in numeric_record(scenario):
        inst, name = ref.split(".", 1)
        record.append((index[inst], var[inst][name].vr, var[inst][name].kind))
    return conns, record


def input_tables(scenario, order: Sequence[str]) -> tuple[list[RecordEntry], np.ndarray, np.ndarray]:
    """The scenario's input-table columns as (slave index, vr, kind), with the values set in initialization
    mode (m,) and before each step (n_steps, m), float64 (Integer/Boolean values are exact)."""
    index = {name: i for i, name in enumerate(order)}
    entries, init, rows = [], [], []
    for inst in order:
        table = scenario.system.instances[inst].input_table
        if table is None:
            continue
        for name in table.columns:
            info = scenario.system.variables[inst][name]
            entries.append((index[inst], info.vr, info.kind))
            first, values = table.samples(name, scenario.experiment.start_time, scenario.experiment.step, scenario.experiment.n_steps)
            init.append(first)
            rows.append(values)
    values = np.stack(rows, axis=1) if rows else np.zeros((scenario.experiment.n_steps, 0))
    return entries, np.array(init, dtype=np.float64), np.ascontiguousarray(values, dtype=np.float64)
