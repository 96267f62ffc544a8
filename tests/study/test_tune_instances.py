"""Tuning evaluations reset the instances of the previous evaluation instead of instantiating afresh
(vsj_cosim.fmi.instance_cache): at points that move the controller's gains, every evaluation (objective,
terms, warnings) equals the fresh-instance one bit for bit, and the store does hand instances out again;
forked pool workers read the problem from memory (nothing of it pickled) and give the serial search's history."""
from __future__ import annotations

import multiprocessing
import threading

import pytest

from conftest import ROOT
from vsj_cosim.study import forked_pool
from vsj_cosim.study.tune import Settings, Tuner
from vsj_cosim.fmi.instance_cache import InstanceCache
from vsj_cosim.study.tune_eval import Problem
from vsj_cosim.study.tune_spec import parse_objective, parse_vary
from vsj_cosim.system.scenario import load_scenario

SINE = ROOT / "scenarios" / "paper_sine.toml"
POINTS = [[1.48, 50.0], [3.0, 20.0], [0.7, 300.0], [1.48, 50.0], [9.0, 5.0]]


def sine_problem() -> Problem:
    scenarios = [load_scenario(SINE, ["experiment.stop_time=0.2"])]
    params = [parse_vary("controller.pid.Kp=0.5:10:log", scenarios), parse_vary("controller.pid.Ki=5:500:log", scenarios)]
    return Problem(scenarios, params, parse_objective("tracking.mean", scenarios) + parse_objective("tracking.max", scenarios),
                   [], "sum", "c")


def test_evaluations_with_reset_instances_equal_fresh_ones():
    problem, kept = sine_problem(), InstanceCache()
    try:
        reused = [problem.evaluate(x, instances=kept) for x in POINTS]
        assert kept.taken >= len(problem.scenarios[0].system.instances) * (len(POINTS) - 1)
    finally:
        kept.clear()
    fresh = [problem.evaluate(x) for x in POINTS]
    for a, b in zip(reused, fresh):
        assert not a.failed and a.error == ""
        assert (a.objective, a.terms, a.constraints, a.violation, a.warnings) == \
            (b.objective, b.terms, b.constraints, b.violation, b.warnings)
    assert len({e.objective for e in fresh}) == len(POINTS) - 1  # the points give different objectives


@pytest.mark.skipif(multiprocessing.get_start_method() != "fork", reason="workers are not forked here")
def test_forked_tuning_workers_take_the_problem_from_memory():
    """A global search on two forked workers: each task carries the point, not the problem (here it cannot be
    pickled: a lock), and the history equals the serial search's bit for bit; the parent forgets it after."""
    runs = {}
    for jobs in (1, 2):
        problem = sine_problem()
        object.__setattr__(problem.scenarios[0], "_unpicklable", threading.Lock())
        outcome = Tuner(problem, Settings(method="global", popsize=3, max_evals=14, jobs=jobs)).run()
        runs[jobs] = [(e.params, e.objective, e.terms, e.warnings, e.error) for e in outcome.history]
    assert runs[1] == runs[2] and len(runs[1]) == 14 and all(not r[4] for r in runs[1])
    assert forked_pool._PROBLEMS == {}  # the pools' store of problems (tune's pools are forked_pool's)
