"""Plots of long runs are drawn from fewer samples that keep every plotted series' envelope."""
from __future__ import annotations

import numpy as np

from vsj_cosim.master.run import Result
from vsj_cosim.output.decimate import for_plots


def test_every_bucket_keeps_each_series_extremes():
    n, buckets = 1_000_003, 500
    rng = np.random.default_rng(5)
    t = np.arange(n) * 1e-5
    a = np.cumsum(rng.standard_normal(n))
    b = np.sin(40 * t) + (np.arange(n) == 777_777) * 9.0  # a one-sample spike
    r = Result(time=t, values={"x.a": a, "x.b": b, "x.c": t > 3}, units={"x.a": "m", "x.b": "", "x.c": ""},
               status="error")
    d = for_plots(r, ["x.a", "x.b", "x.a", "x.missing"], buckets=buckets)
    assert list(d.values) == ["x.a", "x.b"] and d.units == {"x.a": "m", "x.b": ""} and not d.complete
    assert len(d.time) <= 2 + 2 * 2 * buckets + n % buckets and d.time[0] == t[0] and d.time[-1] == t[-1]
    assert np.all(np.diff(d.time) > 0)
    idx = np.searchsorted(t, d.time)
    assert np.array_equal(t[idx], d.time) and np.array_equal(a[idx], d.values["x.a"])  # samples, not made up
    width = n // buckets
    for y, kept in ((a, d.values["x.a"]), (b, d.values["x.b"])):
        for k in range(0, buckets, 37):
            lo, hi = k * width, (k + 1) * width
            inside = kept[(idx >= lo) & (idx < hi)]
            assert inside.min() == y[lo:hi].min() and inside.max() == y[lo:hi].max()
    assert d.values["x.b"].max() == b.max()


def test_short_runs_are_left_alone():
    t = np.arange(1000) * 1e-3
    r = Result(time=t, values={"x.a": np.cos(t), "x.b": t}, units={"x.a": "", "x.b": "s"})
    d = for_plots(r, ["x.b"])
    assert d.time is t and list(d.values) == ["x.b"] and d.values["x.b"] is r.values["x.b"]
