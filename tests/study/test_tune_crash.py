"""Issue 25, item 2, for the searches: a crash inside an FMU (SIGSEGV) in one evaluation of `tune`, `fit` or
`freqresp` costs only that evaluation. Before, it broke their process pool (BrokenProcessPool) and the whole
search died, its results lost; with --jobs 1 it ended the command itself.

Oracles: Probe (tests/fmus_src/Probe) raises SIGSEGV at its first step past crash_time, so a point crashes
exactly when crash_time < stop_time (1 s here); its ramp output is t, so a run that does not crash ends with
ramp = 1 (100 additions of h = 0.01: a few ulps of rounding, far below the 1e-9 used). The toy problem below
crashes its worker at the points it is told to."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import ROOT
from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from test_reliability_sweeps import children_of
from vsj_cosim.cli.app import main
from vsj_cosim.study import forked_pool
from vsj_cosim.study.forked_pool import EvaluationPool

STOP = 1.0
RAMP_TOL = 1e-9  # the ramp's rounding after 100 additions of 0.01 is ~1e-14


def probe_scenario(path: Path, fmu: Path, crash_time: float) -> Path:
    path.write_text(f'''name = "probe_tune"
record = ["p.ramp"]
[experiment]
stop_time = {STOP!r}
step = 0.01
[instances.p]
fmu = "{fmu}"
parameters = {{ crash_time = {crash_time!r} }}
[[metrics]]
kind = "final_value"
name = "end"
signal = "p.ramp"
''')
    return path


def check_history(out: Path) -> list[dict]:
    """Every crashing point is a failed evaluation naming the signal, every other one ran (ramp = 1); both kinds
    were seen (else the test proves nothing); the best is a point that does not crash."""
    h = json.loads((out / "history.json").read_text())
    crashed = [e for e in h["history"] if e["params"]["p.crash_time"] < STOP - 1e-9]
    ran = [e for e in h["history"] if e["params"]["p.crash_time"] > STOP]
    assert crashed and ran, [e["params"] for e in h["history"]]
    for e in crashed:
        assert e["error"].startswith("the worker process running it died of SIGSEGV"), e
        assert not e["feasible"] and e["score"] is None and e["objective"] is None  # +inf and NaN: JSON null
    for e in ran:
        assert e["error"] == "" and abs(e["objective"] - 1.0) < RAMP_TOL, e
    assert h["best"]["params"]["p.crash_time"] > STOP and h["best"]["error"] == ""
    return h["history"]


def test_a_global_tune_over_two_workers_survives_the_points_that_crash(probe, tmp_path, capsys):  # noqa: F811
    before = children_of(os.getpid())
    sc = probe_scenario(tmp_path / "p.toml", probe, 1.5)
    out = tmp_path / "out"
    code = main(["tune", str(sc), "--vary", "p.crash_time=0.2:1.8", "--objective", "end.value", "--method", "global",
                 "--popsize", "6", "--max-evals", "14", "--jobs", "2", "--seed", "3", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert len(check_history(out)) == 14  # the whole budget ran: no point lost beside the crashing ones
    assert children_of(os.getpid()) <= before  # no worker outlives the search


def test_a_tune_with_one_job_runs_a_third_party_fmu_out_of_process(probe, tmp_path):  # noqa: F811
    """The start point crashes: in the command's own process that was its end (status -11, nothing written)."""
    sc = probe_scenario(tmp_path / "p.toml", probe, 0.9)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "vsj_cosim.cli", "tune", str(sc), "--vary", "p.crash_time=0.2:1.8",
                           "--objective", "end.value", "--max-evals", "8", "--jobs", "1", "--out", str(out)],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    history = check_history(out)
    assert history[0]["params"]["p.crash_time"] == 0.9 and history[0]["error"]


@dataclass
class Toy:
    """Evaluates to 2 x; kills its own process with SIGSEGV at the points in `crash` (as a crashing FMU would)."""
    crash: frozenset[float]

    def evaluate(self, point: float, instances=None) -> tuple[float, str]:
        if point in self.crash:
            os.kill(os.getpid(), signal.SIGSEGV)
        return 2.0 * point, ""

    def failed(self, point: float, reason: str) -> tuple[float, str]:
        return float("nan"), reason


@pytest.mark.parametrize("jobs", [1, 3])
def test_a_worker_death_costs_only_the_points_that_kill_it(jobs):
    """Two crashing points among eight, one pool kept over two maps: each crashing point is failed with the
    signal named, every other point's result is its own, in order; the pool works on after; nothing is left."""
    before = children_of(os.getpid())
    pool = EvaluationPool(Toy(frozenset({2.0, 5.0})), jobs, isolate=True)
    try:
        for _round in range(2):
            got = pool.map([float(i) for i in range(8)])
            for i, (value, error) in enumerate(got):
                if i in (2, 5):
                    assert value != value and "died of SIGSEGV" in error, (i, error)
                else:
                    assert (value, error) == (2.0 * i, ""), (i, value, error)
        assert pool.evaluate(3.0) == (6.0, "")  # isolated: a single point runs on the pool too
        value, error = pool.evaluate(5.0)
        assert value != value and "SIGSEGV" in error
    finally:
        pool.close()
    assert children_of(os.getpid()) <= before
    assert forked_pool._PROBLEMS == {}
