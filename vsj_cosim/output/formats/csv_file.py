"""results.csv (vsj_cosim.output.csv_writer): every double exact, streamed while the compiled loop steps."""
from __future__ import annotations

from typing import TYPE_CHECKING

from . import Progress, ResultsFile

if TYPE_CHECKING:
    import numpy as np

    from ...master.observer import RunStart
    from ...result import RunResult


class CsvFile(ResultsFile):
    """results.csv at `path`, the bytes `vsj-cosim run` writes (vsj_cosim.output.csv_writer): streamed from the
    compiled loop's record while it steps where every recorded column is in it, else written when the run
    ends. A failed run's file holds the rows recorded up to the failure; no file is left when there are none."""

    format, file, rank = "csv", "results.csv", 0

    def __init__(self, path, scenario_name: str = ""):
        super().__init__(path, scenario_name)
        self._stream = None

    def run_started(self, start: RunStart) -> None:
        if start.streamed:
            from ..csv_writer import StreamingCsv  # noqa: PLC0415

            self._stream = StreamingCsv(self.path, list(start.record), start.units, start.start_time, start.step)

    def rows_recorded(self, record: np.ndarray, n_complete: int) -> None:
        if self._stream is not None:
            self._stream.feed(record, n_complete)

    def finish(self, result: RunResult, progress: Progress | None = None) -> None:
        stream, self._stream = self._stream, None
        if stream is not None:
            stream.finish(result, progress)
        else:
            self.write(result, progress)

    def write(self, result: RunResult, progress: Progress | None) -> None:
        from ..csv_writer import write_csv  # noqa: PLC0415

        write_csv(self.path, result, progress)

    def abort(self) -> None:
        stream, self._stream = self._stream, None
        if stream is not None:
            stream.abort()
