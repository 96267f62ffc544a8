"""What every stepping algorithm is: a producer of one communication step's operations."""
from __future__ import annotations

from typing import ClassVar, Sequence

from ..ops import Operation


class Algorithm:
    """One communication step as operations on the instances at positions 0..n-1 of the stepping order.
    `ratios[p]`: the step ratio of position p ([instances.X] step_ratio, 1 for most): it steps every ratio-th
    base step with ratio times the step, its inputs set before and its outputs fetched at the end of that
    macro step (Operation.every / .phase), so they hold in between (libcosim's decimation)."""
    name: ClassVar[str] = ""

    def operations(self, ratios: Sequence[int]) -> list[Operation]:
        raise NotImplementedError

    def report(self, order: Sequence[str], reason: str) -> str:
        """The run report's line on the algorithm (after "algorithm: ")."""
        return f"{self.name}, instances {', '.join(order)}"
