"""Outputs as observers of a run (vsj_cosim.master.observer): results.csv written while the compiled loop
steps (CsvFile, one of the formats of vsj_cosim.output.formats), and the samples kept in memory (TimeSeries);
a run's whole result folder is vsj_cosim.output.run_folder.RunFolder. Pass them to
run_scenario(observers=...) or vsj_cosim.api's Simulation.run(observers=...)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..master.observer import Observer, RunStart
from .formats.csv_file import CsvFile  # noqa: F401 - results.csv is a format of the registry (output/formats)

if TYPE_CHECKING:
    from ..result import RunResult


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
