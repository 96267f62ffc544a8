"""Issue 14, defect 3 (remainder): Ctrl-C while a run steps keeps the rows so far, in either backend: the
result set is written with status "interrupted" and the command exits 130. The compiled loop holds no GIL
while it steps, so before the fix it lost every row (KeyboardInterrupt only once the loop had finished)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT

STOP = 40.0  # s of simulated time, paced at real time: the run would take 40 s


def start(out: Path, engine: str, plots: bool = False) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "run", "paper_sine", "--stop-time", str(STOP),
                             "--real-time", *([] if plots else ["--no-plot"]), "-q", "--engine", engine,
                             "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(condition, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not condition():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.05)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_ctrl_c_while_stepping_keeps_the_rows(tmp_path, engine):
    out = tmp_path / "out"
    proc = start(out, engine)
    wait_for(lambda: list(tmp_path.glob(".out.tmp-*")))  # the result set is staged just before the run starts
    time.sleep(2.0)  # stepping in real time
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _stdout, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 10, "the run went on after Ctrl-C"
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err, err
    kept = tmp_path / "out-interrupted"  # the partial rows never take the output folder's place
    assert f"{kept / 'results.csv'}" in err and f"{out} was left as it was" in err, err
    metrics = json.loads((kept / "metrics.json").read_text())
    assert metrics["status"] == "interrupted", metrics
    rows = (kept / "results.csv").read_text().splitlines()[1:]
    assert 100 < len(rows) < STOP / 1e-3, len(rows)  # some seconds of rows, not the whole run
    times = [float(r.split(",", 1)[0]) for r in rows]
    assert times == sorted(times) and abs(times[1] - times[0] - 1e-3) < 1e-12
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out-interrupted"]  # no staging folder left


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_ctrl_c_never_replaces_a_complete_set_and_plots_nothing(tmp_path):
    """Issue 25's probe: an interrupted run replaced the previous complete set with its partial rows, printed
    `wrote ... (complete)` and spent seconds plotting after Ctrl-C. The complete set stays as it was, byte for
    byte; the partial rows go to <out>-interrupted/, without plots."""
    from vsj_cosim.cli import main

    out = tmp_path / "out"
    assert main(["run", "paper_sine", "--stop-time", "0.05", "-q", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert any(name.endswith(".png") for name in before)
    proc = start(out, "c", plots=True)
    wait_for(lambda: list(tmp_path.glob(".out.tmp-*")))
    time.sleep(2.0)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 10 and proc.returncode == 130, err
    assert "(complete)" not in stdout and "interrupted" in stdout, stdout
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    kept = tmp_path / "out-interrupted"
    assert json.loads((kept / "metrics.json").read_text())["status"] == "interrupted"
    assert not list(kept.glob("*.png"))


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
@pytest.mark.parametrize("engine", ["c", "python"])
def test_a_tiny_real_time_factor_waits_quietly_and_ctrl_c_ends_it(tmp_path, engine):
    """Issue 25's probe: --real-time 1e-308 made the compiled loop's wait overflow time_t; nanosleep failed with
    EINVAL and the loop spun at 100 % CPU forever, ignoring Ctrl-C; the Python loop raised OverflowError. The
    wait is now slept in slices of 0.05 s: the process sleeps (its CPU time grows by far less than the wall
    time) and Ctrl-C ends it within a slice and the shutdown."""
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "run", "paper_sine", "--real-time", "1e-308",
                             "--no-plot", "-q", "--engine", engine, "--out", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: list(tmp_path.glob(".out.tmp-*")))
    time.sleep(1.0)  # past start-up: the first step's wait has begun
    cpu0, wall0 = _cpu_seconds(proc.pid), time.monotonic()
    time.sleep(2.0)
    spent, elapsed = _cpu_seconds(proc.pid) - cpu0, time.monotonic() - wall0
    assert proc.poll() is None and spent < 0.25 * elapsed, (spent, elapsed)  # spinning would be ~1.0 x
    proc.send_signal(signal.SIGINT)
    _stdout, err = proc.communicate(timeout=20)
    assert proc.returncode == 130 and "Traceback" not in err, err
