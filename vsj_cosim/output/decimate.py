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


def for_plots(result: Result, refs: Iterable[str], buckets: int = BUCKETS) -> Result:
    """The result reduced to the series `refs`, at the samples that keep their envelopes."""
    refs = [r for r in dict.fromkeys(refs) if r in result.values]
    n = len(result.time)
    values = {r: result.values[r] for r in refs}
    units = {r: result.units.get(r, "") for r in refs}
    if n <= 4 * buckets:
        return dataclasses.replace(result, values=values, units=units)
    idx = keep_indices([values[r] for r in refs], n, buckets)
    return dataclasses.replace(result, time=result.time[idx], values={r: v[idx] for r, v in values.items()},
                               units=units)
