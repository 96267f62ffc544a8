"""Fewer samples for the plots, the same picture: a 1 000 000-step run drawn point by point costs
matplotlib about 2.5 s a figure, for a PNG 880 pixels wide.

for_plots keeps, in each of `buckets` equal slices of the run, the samples where any plotted series
has its minimum or its maximum (and the first and last sample): every series' envelope, peaks and
edges stay exactly where they were, at about 2 x buckets x series samples instead of all of them.
Short runs are returned as they are. Used for the PNGs only; results files keep every sample.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Iterable

import numpy as np

if TYPE_CHECKING:
    from ..master.run import Result

BUCKETS = 2000  # a few per pixel column of an 8 in figure at 110 dpi


def series_of(refs: Iterable[str], available) -> list[str]:
    """The plotted series: each of `refs` once, in order, those in `available` only."""
    return [r for r in dict.fromkeys(refs) if r in available]


def keep_indices(series: list[np.ndarray], n: int, buckets: int = BUCKETS) -> np.ndarray:
    """Sorted sample indices holding each series' minimum and maximum of every bucket."""
    width = n // buckets
    whole = width * buckets
    starts = np.arange(buckets, dtype=np.intp) * width
    keep = [np.array([0, n - 1], dtype=np.intp), np.arange(whole, n, dtype=np.intp)]
    for y in series:
        blocks = np.asarray(y[:whole], dtype=np.float64).reshape(buckets, width)
        keep += [starts + np.argmin(blocks, axis=1), starts + np.argmax(blocks, axis=1)]
    return np.unique(np.concatenate(keep))


def for_plots(result: Result, refs: Iterable[str], buckets: int = BUCKETS, keep: np.ndarray | None = None) -> Result:
    """The result reduced to the series `refs`, at the samples that keep their envelopes (`keep`: those
    indices as StreamingEnvelope found them while the run stepped)."""
    refs = series_of(refs, result.values)
    n = len(result.time)
    values = {r: result.values[r] for r in refs}
    units = {r: result.units.get(r, "") for r in refs}
    if n <= 4 * buckets:
        return dataclasses.replace(result, values=values, units=units)
    idx = keep if keep is not None else keep_indices([values[r] for r in refs], n, buckets)
    return dataclasses.replace(result, time=result.time[idx], values={r: v[idx] for r, v in values.items()},
                               units=units)


class StreamingEnvelope:
    """keep_indices of a run's plotted series, computed bucket by bucket while the compiled loop steps
    (feed(record, n) from its watcher thread, on the second core; numpy's argmin releases the GIL), so that
    the figures can start as soon as the run ends. `columns`: the series' columns in the loop's record;
    `rows`: the rows of the complete run (n_steps + 1, every row recorded)."""

    def __init__(self, columns: list[int], rows: int, buckets: int = BUCKETS):
        self.columns, self.rows, self.buckets = columns, rows, buckets
        self.width = rows // buckets
        self.done = 0  # buckets reduced so far
        self.parts: list[np.ndarray] = []
        self.record: np.ndarray | None = None

    def feed(self, record: np.ndarray, n_complete: int) -> None:
        if self.rows <= 4 * self.buckets:
            return
        self.record = record
        upto = min(n_complete // self.width, self.buckets)
        if upto <= self.done:
            return
        starts = np.arange(self.done, upto, dtype=np.intp) * self.width
        for j in self.columns:
            blocks = record[self.done * self.width:upto * self.width, j].reshape(upto - self.done, self.width)
            self.parts += [starts + np.argmin(blocks, axis=1), starts + np.argmax(blocks, axis=1)]
        self.done = upto

    def indices(self, result: Result, refs: Iterable[str]) -> np.ndarray | None:
        """keep_indices for the finished run, or None where they must be computed from the result: a run
        cut short or decimated, or series that are not the streamed record's columns."""
        refs = series_of(refs, result.values)
        # a Boolean column (a saturation flag) is the record's 0/1 column converted, not a view of it:
        # argmin/argmax, which take the first extreme, find the same samples in either
        if (self.record is None or len(result.time) != self.rows or self.rows <= 4 * self.buckets
                or len(refs) != len(self.columns)
                or not all(np.may_share_memory(result.values[r], self.record) or result.values[r].dtype == bool
                           for r in refs)):
            return None
        self.feed(self.record, self.rows)  # the buckets completed after the watcher's last call
        whole = self.width * self.buckets
        fixed = [np.array([0, self.rows - 1], dtype=np.intp), np.arange(whole, self.rows, dtype=np.intp)]
        return np.unique(np.concatenate(fixed + self.parts))
