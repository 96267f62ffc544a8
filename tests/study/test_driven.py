"""Driving an input by a series (vsj_cosim.study.driven, `fit --drive`, `freqresp --input`): row k is the value
applied from t_k to t_k+1. Replaying what the plant was given in a closed-loop run reproduces that run bit for
bit; the column as the master records an input (the value of the step that ended at t_k) is one row late."""
from __future__ import annotations

import numpy as np
import pytest

from vsj_cosim.cli.commands.common import load
from vsj_cosim.errors import ScenarioError
from vsj_cosim.master.run import run_scenario
from vsj_cosim.study.driven import drive


def test_replaying_the_applied_torque_reproduces_the_closed_loop_bit_for_bit():
    sc = load("rated_step", ["experiment.stop_time=0.8"], quiet=True)
    sc = sc.with_experiment(record=["plant.tau_R", "plant.theta_R"])
    closed = run_scenario(sc, log=lambda _m: None)
    recorded = closed.values["plant.tau_R"]
    applied = np.append(recorded[1:], recorded[-1])           # row k: the torque of the step from t_k
    replay, notes = drive(sc, {"plant.tau_R": (closed.time, applied)})
    assert notes == ["the connection controller.tau_R -> plant.tau_R is replaced by the given series"]
    assert not any(c.dst == "plant.tau_R" for c in replay.system.connections)
    assert any(c.dst == "plant.tau_R" for c in sc.system.connections)  # the original is left as it was
    opened = run_scenario(replay, log=lambda _m: None)
    assert np.array_equal(opened.values["plant.theta_R"], closed.values["plant.theta_R"])
    late, _notes = drive(sc, {"plant.tau_R": (closed.time, recorded)})
    assert not np.array_equal(run_scenario(late, log=lambda _m: None).values["plant.theta_R"],
                              closed.values["plant.theta_R"])


def test_only_real_inputs_can_be_driven():
    sc = load("rated_step", quiet=True)
    t = np.array([0.0, 1.0])
    for key, message in [("plant.theta_R", "only Real inputs can be driven"), ("nope.u", "unknown instance 'nope'"),
                         ("plant.nope", "has no variable 'nope'")]:
        with pytest.raises(ScenarioError, match=message):
            drive(sc, {key: (t, t)})
