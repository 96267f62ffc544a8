"""results.parquet (vsj_cosim.output.parquet_writer, via pyarrow: the extra `parquet`)."""
from __future__ import annotations

from typing import TYPE_CHECKING

from . import Progress, ResultsFile

if TYPE_CHECKING:
    from ...result import RunResult


class ParquetFile(ResultsFile):
    format, file, rank = "parquet", "results.parquet", 20

    @classmethod
    def check_available(cls) -> None:
        from ..parquet_writer import require_pyarrow  # noqa: PLC0415

        require_pyarrow()

    def write(self, result: RunResult, progress: Progress | None) -> None:
        from ..parquet_writer import write_parquet  # noqa: PLC0415

        write_parquet(self.path, result, self.scenario_name)
