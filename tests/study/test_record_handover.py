"""A pool worker's record reaches the parent through a file in /dev/shm (vsj_cosim.study.record_handover):
the same columns in the same order, Booleans and Strings kept, the arrays writable without touching the
file, the file gone once landed; without /dev/shm the pipe carries the record as before; and a sweep leaves
no file behind, the unlanded ones of a stopped sweep included."""
from __future__ import annotations

import glob
import multiprocessing
import os

import numpy as np
import pytest

from test_instance_reuse import SINE, assert_same
from vsj_cosim.result import RunResult
from vsj_cosim.study import record_handover
from vsj_cosim.study.sweep import run_sweep
from vsj_cosim.study.sweep_dask import seed_combinations
from vsj_cosim.system.scenario import load_scenario

pytestmark = pytest.mark.skipif(not os.path.isdir(record_handover.SHM), reason="no /dev/shm here")


def _result(n: int) -> RunResult:
    return RunResult(time=np.linspace(0.0, 1.0, n),
                     values={"a.x": np.arange(n, dtype=float), "a.flag": np.arange(n) % 2 == 0,
                             "a.name": np.array(["s%d" % i for i in range(n)], dtype=object),
                             "a.count": np.arange(n, dtype=np.int32)},
                     units={"a.x": "m"}, status="error", error="why", steps=n - 1, loop_time=0.5)


@pytest.mark.parametrize("n", [0, 1, 1000])
def test_a_record_comes_back_whole_and_its_file_goes(tmp_path, monkeypatch, n):
    monkeypatch.setattr(record_handover, "SHM", str(tmp_path))
    sent = _result(n)
    shipped = record_handover.ship(sent, str(tmp_path / "rec-"))
    assert isinstance(shipped, record_handover.Shipped)
    assert "a.name" in shipped.rest.values and "a.x" not in shipped.rest.values  # Strings go by the pipe
    got = record_handover.land(shipped)
    assert list(tmp_path.iterdir()) == []
    assert list(got.values) == list(sent.values)
    assert np.array_equal(got.time, sent.time)
    for name, v in sent.values.items():
        assert got.values[name].dtype == v.dtype and np.array_equal(got.values[name], v), name
    assert (got.status, got.error, got.steps, got.loop_time, got.units) == ("error", "why", n - 1, 0.5, {"a.x": "m"})
    if n:
        got.values["a.x"][0] = 42.0  # copy-on-write: writable like any result's arrays


def test_without_a_tmpfs_the_record_itself_is_returned(monkeypatch):
    monkeypatch.setattr(record_handover, "SHM", "/nonexistent-dir")
    sent = _result(3)
    assert record_handover.ship(sent, "/nonexistent-dir/rec-") is sent


def test_an_unwritable_file_returns_the_record_and_leaves_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(record_handover, "SHM", str(tmp_path))
    sent = _result(3)
    assert record_handover.ship(sent, str(tmp_path / "no-such-dir" / "rec-")) is sent
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(multiprocessing.get_start_method() != "fork", reason="workers are not forked here")
def test_a_pool_sweep_hands_over_through_shm_and_equals_the_pipe_and_serial(monkeypatch):
    combos = seed_combinations(load_scenario(SINE, ["experiment.stop_time=0.05"]), range(1, 5))
    landed = []
    real_land = record_handover.land
    monkeypatch.setattr(record_handover, "land", lambda s: landed.append(s.path) or real_land(s))
    by_shm = run_sweep(combos, jobs=2)
    assert len(landed) == len(combos)  # every record came through a file, not the pipe
    assert glob.glob(os.path.join(record_handover.SHM, f"vsj-cosim-record-{os.getpid()}-*")) == []
    monkeypatch.setattr(record_handover, "SHM", "/nonexistent-dir")
    by_pipe = run_sweep(combos, jobs=2)
    assert len(landed) == len(combos)
    serial = run_sweep(combos, jobs=1)
    assert_same(by_shm, serial)
    assert_same(by_pipe, serial)


def test_leftovers_of_a_stopped_sweep_are_removed(tmp_path):
    stem = str(tmp_path / "vsj-cosim-record-1-2-")
    for name in ("a", "b"):
        (tmp_path / f"vsj-cosim-record-1-2-{name}").write_bytes(b"x")
    (tmp_path / "vsj-cosim-record-1-20-c").write_bytes(b"x")  # another sweep's (token 20): kept
    (tmp_path / "keep").write_bytes(b"x")
    record_handover.remove_leftovers(stem)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep", "vsj-cosim-record-1-20-c"]
