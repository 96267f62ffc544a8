"""Plots of long runs are drawn from fewer samples that keep every plotted series' envelope."""
from __future__ import annotations

import numpy as np

from vsj_cosim.master.run import Result
from vsj_cosim.output.decimate import StreamingEnvelope, for_plots, keep_indices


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


def _record(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rec = np.cumsum(rng.standard_normal((n, 4)), axis=0)
    rec[:, 2] = np.round(rec[:, 2])  # ties: argmin/argmax take the first, as keep_indices does
    return rec


def test_the_envelope_found_while_stepping_equals_the_one_found_after():
    """Fed in the uneven chunks the watcher thread sees (bucket edges fall inside chunks), then finished
    on the whole run: the same indices as keep_indices on the result's columns."""
    n, buckets = 250_007, 300
    rec = _record(n)
    t = np.arange(n) * 1e-4
    result = Result(time=t, values={"a.x": rec[:, 0], "a.y": rec[:, 1], "a.z": rec[:, 2]}, units={})
    env = StreamingEnvelope([2, 0], n, buckets)
    for done in (0, 1, 833, 834, 50_000, 50_001, 123_456, 249_000):  # the last rows only after the run
        env.feed(rec, done)
    got = env.indices(result, ["a.z", "a.x"])
    assert got is not None and np.array_equal(got, keep_indices([rec[:, 2], rec[:, 0]], n, buckets))
    assert np.array_equal(for_plots(result, ["a.z", "a.x"], buckets, keep=got).time,
                          for_plots(result, ["a.z", "a.x"], buckets).time)


def test_the_envelope_is_not_used_for_a_result_it_did_not_see():
    n, buckets = 100_000, 100
    rec = _record(n)
    env = StreamingEnvelope([0], n, buckets)
    env.feed(rec, n)
    t = np.arange(n) * 1e-4
    assert env.indices(Result(time=t, values={"a.x": rec[:, 0].copy()}, units={}), ["a.x"]) is None  # a copy
    assert env.indices(Result(time=t[:-1], values={"a.x": rec[:-1, 0]}, units={}), ["a.x"]) is None  # cut short
    assert env.indices(Result(time=t, values={"a.x": rec[:, 0], "a.y": rec[:, 1]}, units={}), ["a.x", "a.y"]) is None
    assert env.indices(Result(time=t, values={"a.x": rec[:, 0]}, units={}), ["a.x"]) is not None
