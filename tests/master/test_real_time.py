"""Real-time pacing (`--real-time [FACTOR]`): the run takes about (stop - start) / FACTOR of wall time, reports
the achieved factor, worst lag and overrun steps, and its results are those of an unpaced run (both backends)."""
from __future__ import annotations

import time

import numpy as np
import pytest

from vsj_cosim.master.run import run_scenario
from vsj_cosim.resources import shipped_scenarios
from vsj_cosim.system.scenario import load_scenario


@pytest.mark.parametrize("engine", ["c", "python"])
def test_paced_run_takes_its_time_and_changes_nothing(engine):
    sc = load_scenario(shipped_scenarios() / "paper_sine.toml", ["experiment.stop_time=0.3"])
    ref = run_scenario(sc, engine=engine)
    sc = sc.with_options(real_time=2.0)  # 0.3 s of simulated time in 0.15 s
    said: list[str] = []
    started = time.perf_counter()
    res = run_scenario(sc, engine=engine, log=said.append)
    wall = time.perf_counter() - started
    assert 0.14 < wall < 1.0
    for key in ref.values:
        np.testing.assert_array_equal(res.values[key], ref.values[key])
    p = res.pacing
    assert p["factor"] == 2.0 and p["steps"] == 300 and 1.5 < p["achieved"] <= 2.0 + 1e-6
    assert 0 <= p["overruns"] <= 300 and p["worst_lag_s"] >= 0
    assert any(s.startswith("real time: factor 2 asked") for s in said)
