"""results.mat for MATLAB and Simulink (vsj_cosim.output.mat_writer, via scipy)."""
from __future__ import annotations

from typing import TYPE_CHECKING

from . import Progress, ResultsFile

if TYPE_CHECKING:
    from ...result import RunResult


class MatFile(ResultsFile):
    format, file, rank = "mat", "results.mat", 10

    def write(self, result: RunResult, progress: Progress | None) -> None:
        from ..mat_writer import write_mat  # noqa: PLC0415

        write_mat(self.path, result)
