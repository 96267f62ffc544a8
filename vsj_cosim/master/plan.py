"""The stepping plan: validation of its plain tables and the one store layout of both steppers.

compile_plan groups the exchanged and recorded values into fmi2Get/fmi2Set batches over one value store
per type. The Python stepper (step_python, through layout.py) runs on exactly this plan; fastloop.c's
compile_plan builds the same batches in C, so both steppers make the same
fmi2 calls in the same order (see fastloop.h) and record the same values bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

from ..fmi.types import STEPPED as TYPE_NAMES
from ..fmi.types import TYPE_CODES, base_type, status_name

ALGORITHMS = {"gauss-seidel": 0, "jacobi": 1}

Connection = tuple[int, int, int, int, str]  # (src index, src vr, dst index, dst vr, type)
RecordEntry = tuple[int, int, str]  # (instance index, vr, type)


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
    """One fmi2Get<T> (fetch into store[type][offset:]) or fmi2Set<T> (push, values from store[type][src])."""
    inst: int
    type: int
    vrs: list[int] = field(default_factory=list)
    offset: int = 0
    src: list[int] = field(default_factory=list)


@dataclass
class CompiledPlan:
    fetch: list[list[Batch]]  # per order position, the non-empty batches in type order
    push: list[list[Batch]]
    sizes: list[int]  # store size per type
    columns: list[tuple[int, int]]  # per record entry: (type, store index)


def _type_code(name: str, where: str) -> int:
    try:
        return TYPE_CODES[name]
    except KeyError:
        raise ValueError(f"{where}: type {name!r} must be one of {sorted(TYPE_CODES)}") from None


def check_arguments(n_instances: int, connections: Sequence[Connection], order: Sequence[int], algorithm: str,
                    step: float, n_steps: int, record: Sequence[RecordEntry]) -> tuple[list, list[int], int, list]:
    """Returns (connections with type codes, order, algorithm code, record with type codes)."""
    if n_instances <= 0:
        raise ValueError("run_plan: no slaves given")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"run_plan: algorithm {algorithm!r} must be one of {sorted(ALGORITHMS)}")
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
        conns.append((int(src), int(src_vr), int(dst), int(dst_vr), _type_code(typ, where)))
    rec = []
    for i, (inst, vr, typ) in enumerate(record):
        where = f"run_plan: record[{i}]"
        if not 0 <= inst < n_instances:
            raise ValueError(f"{where}: instance index out of range 0..{n_instances - 1}")
        rec.append((int(inst), int(vr), _type_code(typ, where)))
    return conns, order, ALGORITHMS[algorithm], rec


def compile_plan(connections: list, order: list[int], record: list) -> CompiledPlan:
    """The store layout and batches, exactly as fastloop.c's compile_plan builds them."""
    sizes = [0, 0, 0]
    fetch: dict[tuple[int, int], Batch] = {}
    for inst in order:
        for typ in range(3):
            b = Batch(inst, typ, offset=sizes[typ])
            wanted = [c[1] for c in connections if c[0] == inst and c[4] == typ]
            wanted += [r[1] for r in record if r[0] == inst and r[2] == typ]
            b.vrs = list(dict.fromkeys(wanted))
            sizes[typ] += len(b.vrs)
            fetch[inst, typ] = b
    push: dict[tuple[int, int], Batch] = {(inst, typ): Batch(inst, typ) for inst in order for typ in range(3)}
    for src, src_vr, dst, dst_vr, typ in connections:
        f = fetch[src, typ]
        push[dst, typ].vrs.append(dst_vr)
        push[dst, typ].src.append(f.offset + f.vrs.index(src_vr))
    columns = [(typ, fetch[inst, typ].offset + fetch[inst, typ].vrs.index(vr)) for inst, vr, typ in record]
    return CompiledPlan(fetch=[[fetch[i, t] for t in range(3) if fetch[i, t].vrs] for i in order],
                        push=[[push[i, t] for t in range(3) if push[i, t].vrs] for i in order],
                        sizes=sizes, columns=columns)


def scenario_tables(scenario, order: Sequence[str]) -> tuple[list[Connection], list[RecordEntry]]:
    """run_plan's connection and record tables for a vsj_cosim.system.scenario.Scenario, with slave index
    i = position of the instance in `order` (the master's stepping order); record columns follow
    scenario.record."""
    index = {name: i for i, name in enumerate(order)}
    var = scenario.variables
    conns = [(index[c.src_instance], var[c.src_instance][c.src_variable].vr, index[c.dst_instance],
              var[c.dst_instance][c.dst_variable].vr, base_type(var[c.dst_instance][c.dst_variable].type))
             for c in scenario.connections]
    record = []
    for ref in scenario.record:
        inst, name = ref.split(".", 1)
        record.append((index[inst], var[inst][name].vr, base_type(var[inst][name].type)))
    return conns, record
