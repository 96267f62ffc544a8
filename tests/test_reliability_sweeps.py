"""Issue 14, defects 4 and 9: a sweep's workers die with their parent; SIGINT to the parent stops the sweep
(exit 130, the finished combinations kept and the summary saying which ran); an early SIGINT gives no
traceback; a killed sweep leaves the output folder holding one complete set."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from scenario_files import scenario_text
from sweep_checks import check_interrupted_sweep

# Six combinations paced at real time (1.5 s each), two workers: about 4.5 s of stepping after start-up.
SWEEP = scenario_text({"stop_time": 1.5, "step": 0.001},
                      {"plant": ("VSJPlant", {"tau_M": 0.64, "theta_R_start": 3.0})}, name="slow") + '''\
[sweep.parameters]
"plant.tau_L" = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
'''


def children_of(pid: int) -> set[int]:
    """Every live descendant of pid (from /proc)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] != "Z":
                parents[int(entry.name)] = int(fields[1])
    out, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parents.items() if p in frontier} - out
        out |= frontier
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def start(scen: Path, out: Path, *extra: str, jobs: str = "2") -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "run", str(scen), "--out", str(out), "--jobs", jobs,
                             "--no-plot", "-q", *extra], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def reap(workers: set[int]) -> None:
    """A test that fails must not leave workers behind (before the fix they waited forever)."""
    for w in workers:
        if alive(w):
            try:
                os.kill(w, signal.SIGKILL)
            except OSError:
                pass


def wait_for_workers(proc: subprocess.Popen, n: int = 2, timeout: float = 20.0) -> set[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        kids = children_of(proc.pid)
        if len(kids) >= n:
            return kids
        time.sleep(0.05)
    raise AssertionError("the sweep started no workers")


@pytest.mark.slow
@pytest.mark.parametrize("jobs", ["2", "1"])  # worker processes; in-process (the compiled loop's stop flag)
def test_sigint_to_the_parent_stops_the_sweep_and_keeps_what_finished(tmp_path, jobs):
    scen = tmp_path / "slow.toml"
    scen.write_text(SWEEP)
    out = tmp_path / "out"
    proc = start(scen, out, "--real-time", jobs=jobs)
    workers = wait_for_workers(proc) if jobs != "1" else set()
    t0 = time.monotonic()
    # Until a worker has written a combination's last file; then a moment for its result to reach the parent
    # (a pickle of a few kB), far shorter than the 1.5 s of real time the next combinations still run.
    while not list(tmp_path.glob(".out.tmp-*/*/scenario.resolved.toml")):
        assert time.monotonic() - t0 < 60
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)  # to the parent alone, as `kill -INT` does
    combinations = check_interrupted_sweep(proc, out, rows=1502)
    assert not all(c["ran"] for c in combinations), combinations
    time.sleep(0.5)
    survivors = [w for w in workers if alive(w)]
    reap(workers)
    assert not survivors, "a worker outlived the interrupted sweep"


@pytest.mark.slow
def test_a_killed_sweep_leaves_one_complete_set_and_no_worker(tmp_path):
    scen = tmp_path / "slow.toml"
    scen.write_text(SWEEP.replace("stop_time = 1.5", "stop_time = 0.5"))
    out = tmp_path / "runs" / "out"
    first = start(scen, out)
    first.communicate(timeout=120)
    assert first.returncode == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    rng = random.Random(14)
    for trial in range(2):
        proc = start(scen, out, "--real-time")
        workers = wait_for_workers(proc)
        time.sleep(rng.uniform(0.2, 2.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and any(alive(w) for w in workers):
            time.sleep(0.05)
        survivors = [w for w in workers if alive(w)]
        reap(workers)
        assert not survivors, f"trial {trial}: workers outlived their killed parent"
        now = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
        assert now == before, f"trial {trial}: the folder no longer holds the complete previous set"


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_an_early_sigint_gives_no_traceback(tmp_path):
    scen = tmp_path / "slow.toml"
    scen.write_text(SWEEP)
    for delay in (0.3, 0.8, 1.5):
        proc = start(scen, tmp_path / f"out{delay}", "--real-time")
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
        assert proc.returncode in (130, -signal.SIGINT), (delay, proc.returncode, err)
        assert "Traceback" not in err and "KeyboardInterrupt" not in err, (delay, err)


@pytest.mark.slow
def test_workers_of_a_killed_tune_exit_with_it(tmp_path):
    """Issue 25's probe: kill -9 of `vsj-cosim tune` left its pool workers alive for minutes, holding the
    caller's pipes. Its workers are set up as a sweep's: they exit when the parent is gone."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "tune", str(ROOT / "scenarios" / "paper_sine.toml"),
                             "--vary", "controller.pid.Kp=0.3:30:log", "--objective", "tracking.mean",
                             "--method", "global", "--jobs", "2", "--max-evals", "400", "--stop-time", "0.5",
                             "--out", str(tmp_path / "out")], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    workers = wait_for_workers(proc, timeout=60.0)
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(alive(w) for w in workers):
        time.sleep(0.05)
    survivors = [w for w in workers if alive(w)]
    reap(workers)
    assert not survivors, "tune workers outlived their killed parent"
