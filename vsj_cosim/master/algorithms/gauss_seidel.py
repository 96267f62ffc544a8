"""Gauss-Seidel: each instance in the stepping order is set from the newest outputs, then steps, then is read,
so it sees what the ones before it have just computed."""
from __future__ import annotations

from typing import Sequence

from ..ops import FETCH, PUSH, STEP, Operation, macro
from .base import Algorithm


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def operations(self, ratios: Sequence[int]) -> list[Operation]:
        ops: list[Operation] = []
        for position, ratio in enumerate(ratios):
            ops += [macro(PUSH, position, ratio), macro(STEP, position, ratio), macro(FETCH, position, ratio)]
        return ops

    def report(self, order: Sequence[str], reason: str) -> str:
        return f"gauss-seidel, order {' -> '.join(order)} ({reason})"
