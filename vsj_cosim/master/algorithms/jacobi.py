"""Jacobi: every instance is set from the outputs of the step's start before any steps, then all step, then all
are read (each instance's step is independent of the others')."""
from __future__ import annotations

from typing import Sequence

from ..ops import FETCH, PUSH, STEP, Operation, macro
from .base import Algorithm


class Jacobi(Algorithm):
    name = "jacobi"

    def operations(self, ratios: Sequence[int]) -> list[Operation]:
        return [macro(code, position, ratio) for code in (PUSH, STEP, FETCH) for position, ratio in enumerate(ratios)]

    def report(self, order: Sequence[str], reason: str) -> str:
        return (f"jacobi (all instances step on the outputs of the previous communication point; "
                f"instances: {', '.join(order)})")
