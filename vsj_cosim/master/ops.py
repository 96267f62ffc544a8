"""The operations of a communication step, the one vocabulary of the plan (vsj_cosim.master.plan), the Python
loop (step_python) and the compiled loop (fastloop.c, whose enum is generated from OP_NAMES by
fastloop/_build.py): an algorithm (vsj_cosim.master.algorithms) lists them, both loops execute the list.

At base step k (t = start_time + k * step) an operation runs iff k % every == phase: PUSH sets the instance's
inputs from the store (its push batches), STEP calls its doStep from t with every * step, FETCH reads its
outputs into the store (its fetch batches)."""
from __future__ import annotations

from typing import NamedTuple

OP_NAMES = ("PUSH", "STEP", "FETCH")
PUSH, STEP, FETCH = range(len(OP_NAMES))


class Operation(NamedTuple):
    code: int       # PUSH, STEP or FETCH
    position: int   # the instance's position in the stepping order
    every: int = 1  # runs at the base steps k with k % every == phase
    phase: int = 0


def macro(code: int, position: int, ratio: int) -> Operation:
    """An operation of an instance that steps every `ratio` base steps: its inputs are set and its step taken at
    the macro step's first base step, its outputs read at its last (they hold until then)."""
    return Operation(code, position, ratio, ratio - 1 if code == FETCH else 0)


def due(ops: list[Operation], k: int) -> list[Operation]:
    """The operations of base step k, in order."""
    return [op for op in ops if k % op.every == op.phase]


def cycle(ops: list[Operation]) -> int:
    """The number of base steps after which the operations repeat (the least common multiple of `every`)."""
    from math import lcm  # noqa: PLC0415

    return lcm(*[op.every for op in ops]) if ops else 1
