"""Outputs as observers of a run (vsj_cosim.master.observer): results.csv written while the compiled loop
steps, and the samples kept in memory. Pass them to run_scenario(observers=...) or vsj_cosim.api's
Simulation.run(observers=...)."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..master.observer import Observer, RunStart

if TYPE_CHECKING:
    from ..result import RunResult


class CsvFile(Observer):
    """results.csv at `path`, the bytes `vsj-cosim run` writes (vsj_cosim.output.csv_writer): streamed from the
    compiled loop's record while it steps where every recorded column is in it, else written when the run
    ends. A failed run's file holds the rows recorded up to the failure; no file is left when there are none."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        self._stream = None

    def run_started(self, start: RunStart) -> None:
        if start.streamed:
            from .csv_writer import StreamingCsv  # noqa: PLC0415

            self._stream = StreamingCsv(self.path, list(start.record), start.units, start.start_time, start.step)

    def rows_recorded(self, record: np.ndarray, n_complete: int) -> None:
        if self._stream is not None:
            self._stream.feed(record, n_complete)

    def run_ended(self, result: RunResult | None) -> None:
        stream, self._stream = self._stream, None
        if result is None:
            if stream is not None:
                stream.abort()
            return
        if stream is not None:
            stream.finish(result)
        else:
            from .csv_writer import write_csv  # noqa: PLC0415

            write_csv(self.path, result)


class TimeSeries(Observer):
    """The run's samples in memory (libcosim's time_series_observer). While the compiled loop steps,
    latest() gives the newest complete row of the numeric record (engine "c"; None before the first and with
    the Python loop); once the run has ended, `result` is its result and series(name) its samples."""

    def __init__(self) -> None:
        self.start: RunStart | None = None
        self.result: RunResult | None = None
        self._rows: tuple[np.ndarray, int] | None = None  # (record, complete rows): swapped in one store

    def run_started(self, start: RunStart) -> None:
        self.start, self.result, self._rows = start, None, None

    def rows_recorded(self, record: np.ndarray, n_complete: int) -> None:
        self._rows = (record, n_complete)

    def run_ended(self, result: RunResult | None) -> None:
        self.result = result

    def latest(self) -> tuple[float, dict[str, float]] | None:
        """(t, {name: value}) of the newest row complete while the compiled loop steps."""
        rows, start = self._rows, self.start
        if rows is None or start is None or rows[1] < 1:
            return None
        record, n = rows
        k = n - 1
        return start.start_time + k * start.step, {name: float(record[k, j]) for j, name in enumerate(start.columns)}

    def series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(time, values) of a recorded variable once the run has ended."""
        result = self.result
        if result is None:
            raise LookupError("the run has not ended (or ended without a result): no series yet")
        return result.time, result[name]
