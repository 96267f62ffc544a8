"""The Scenario's four parts (system/scenario.py): frozen, changed only by copy, and a sweep's combinations
independent of each other and of the scenario they come from."""
from __future__ import annotations

import dataclasses

import pytest

from vsj_cosim.resources import shipped_scenarios
from vsj_cosim.system.scenario import (Experiment, RunOptions, Scenario, Study, SystemStructure, load_scenario,
                                       override_scenario)

SINE = shipped_scenarios() / "paper_sine.toml"
OPEN_LOOP = shipped_scenarios() / "paper_open_loop.toml"


def test_a_scenario_and_each_of_its_parts_are_frozen():
    sc = load_scenario(SINE)
    assert (type(sc.system), type(sc.experiment), type(sc.study), type(sc.options)) == \
        (SystemStructure, Experiment, Study, RunOptions)
    for part, key in ((sc, "name"), (sc.system, "instances"), (sc.experiment, "step"), (sc.study, "metrics"),
                      (sc.options, "real_time")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(part, key, None)


def test_a_changed_part_is_a_new_scenario_and_the_old_one_is_as_it_was():
    sc = load_scenario(SINE)
    stop, step = sc.experiment.stop_time, sc.experiment.step
    short = sc.with_experiment(stop_time=0.5).with_options(real_time=2.0)
    assert isinstance(short, Scenario)
    assert (short.experiment.stop_time, short.experiment.step, short.options.real_time) == (0.5, step, 2.0)
    assert short.experiment.n_steps == round((0.5 - sc.experiment.start_time) / step)  # from the times
    assert (sc.experiment.stop_time, sc.options.real_time) == (stop, None)
    assert short.system is sc.system and short.study is sc.study  # the parts not changed are shared


def test_experiment_overrides_of_a_loaded_scenario_give_a_copy():
    sc = load_scenario(SINE)
    again = override_scenario(sc, ["experiment.stop_time=0.25", "experiment.algorithm=jacobi"])
    assert (again.experiment.stop_time, again.experiment.algorithm) == (0.25, "jacobi")
    assert (sc.experiment.stop_time, sc.experiment.algorithm) == (load_scenario(SINE).experiment.stop_time,
                                                                  "gauss-seidel")


def test_each_sweep_combination_has_its_own_instances_and_no_sweep():
    sc = load_scenario(OPEN_LOOP)
    combos = sc.combinations()
    (key, values), = sc.study.sweep.items()  # paper_open_loop sweeps one parameter
    inst, var = key.split(".", 1)
    assert [c.system.instances[inst].parameters[var] for _label, c in combos] == list(values)
    assert all(not c.study.sweep and c.study.sweep_labels is None for _label, c in combos)
    combos[0][1].system.instances[inst].parameters[var] = -1.0
    assert combos[1][1].system.instances[inst].parameters[var] == values[1]
    assert sc.system.instances[inst].parameters.get(var) != -1.0 and sc.study.sweep == {key: values}
