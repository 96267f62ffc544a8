"""The local pool's forked workers take each combination from their copy of the parent's memory: a task
carries the sweep's token and an index, never the Scenario, the engine or finish. Checked with
combinations and a finish that cannot be pickled at all (a lambda), which a pool that pickled its tasks
could not run; the results equal the serial run's bit for bit, and the parent forgets the sweep after."""
from __future__ import annotations

import multiprocessing
import threading

import pytest

from test_instance_reuse import SINE, assert_same
from vsj_cosim.study import sweep
from vsj_cosim.study.sweep import run_sweep
from vsj_cosim.study.sweep_dask import seed_combinations
from vsj_cosim.system.scenario import load_scenario

pytestmark = pytest.mark.skipif(multiprocessing.get_start_method() != "fork", reason="workers are not forked here")


def test_forked_workers_run_combinations_that_cannot_be_pickled():
    lock = threading.Lock()  # not picklable: a pool that pickled its tasks fails on it
    combos = seed_combinations(load_scenario(SINE, ["experiment.stop_time=0.05"]), range(1, 5))
    for _label, sc in combos:
        object.__setattr__(sc, "_unpicklable", lock)
    pooled = run_sweep(combos, jobs=2, finish=lambda i, label, sc, result, error: (i, label, result))
    assert [(i, label) for _l, (i, label, _r), _e in pooled] == [(i, c[0]) for i, c in enumerate(combos)]
    assert_same([(label, r, e) for label, (_i, _l2, r), e in pooled], run_sweep(combos, jobs=1))
    assert sweep._SWEEPS == {}
