"""The FMUs' DefaultExperiment where a scenario leaves start/stop/step out, per-FMU default tolerances,
record_interval and on_nonfinite: values, origins (for the header) and the errors."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.errors import ScenarioError
from vsj_cosim.fmi import fmus
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario


def test_one_fmu_runs_with_its_default_experiment_as_fmpy_does(tmp_path, probe):
    sc = load_scenario(write_scenario(tmp_path / "s.toml", experiment={}, instances={"p": (probe, {})},
                                      record=["p.ramp"]))
    assert (sc.experiment.start_time, sc.experiment.stop_time, sc.experiment.step) == (0.0, 1.0, 0.1)
    assert sc.experiment.origins == {k: "DefaultExperiment of p" for k in ("start_time", "stop_time", "step")}
    assert sc.experiment.origin_lines()[1] == "  stop_time = 1 s from the DefaultExperiment of p"
    res = run_scenario(sc)
    ref = simulate_fmu(str(probe), output=["ramp"])  # fmpy: DefaultExperiment, output_interval = stepSize
    np.testing.assert_array_equal(res.time, ref["time"])


def test_disagreeing_default_experiments_ask_for_the_key(tmp_path, probe):
    f = write_scenario(tmp_path / "s.toml", experiment={"stop_time": 1.0}, instances={
        "p": (probe, {}), "plant": (fmus.own_fmu_path("VSJPlant"), {})})
    with pytest.raises(ScenarioError, match=r"experiment\.step.*differ \(p: 0.1, plant: 0.001\): give experiment.step"):
        load_scenario(f)


def test_each_fmu_gets_its_own_default_tolerance_unless_the_scenario_sets_one(tmp_path, probe):
    inst = {"p": (probe, {}), "plant": (fmus.own_fmu_path("VSJPlant"), {})}
    sc = load_scenario(write_scenario(tmp_path / "a.toml", experiment=dict(stop_time=0.1, step=1e-3), instances=inst))
    assert sc.experiment.tolerance_of("p") is None and sc.experiment.tolerance_of("plant") == 1e-6
    assert "tolerance: each FMU's DefaultExperiment tolerance (plant: 1e-06)" in sc.experiment.origin_lines()[-1]
    sc = load_scenario(write_scenario(tmp_path / "b.toml", experiment=dict(start_time=0.0, stop_time=0.1, step=1e-3, tolerance=1e-4),
                                      instances=inst))
    assert sc.experiment.tolerance_of("p") == sc.experiment.tolerance_of("plant") == 1e-4 and sc.experiment.origin_lines() == []


@pytest.mark.parametrize("engine", ["c", "python"])
def test_record_interval_keeps_every_nth_row(tmp_path, probe, engine):
    full = run_scenario(load_scenario(write_scenario(tmp_path / "a.toml", experiment=dict(stop_time=1.0, step=0.1),
                                                     instances={"p": (probe, {})}, record=["p.ramp"])), engine=engine)
    sc = load_scenario(write_scenario(tmp_path / "b.toml", experiment=dict(stop_time=1.0, step=0.1, record_interval=0.3),
                                      instances={"p": (probe, {})}, record=["p.ramp"]))
    res = run_scenario(sc, engine=engine)
    np.testing.assert_array_equal(res.time, full.time[::3])
    np.testing.assert_array_equal(res.values["p.ramp"], full.values["p.ramp"][::3])


@pytest.mark.parametrize("experiment, key, message", [
    (dict(stop_time=1.0, step=0.1, record_interval=0.25), "record_interval", "whole multiple of the step"),
    (dict(stop_time=1.0, step=0.1, record_interval=2.0), "record_interval", "not longer than the run"),
    (dict(stop_time=1.0, step=0.1, on_nonfinite="ignore"), "on_nonfinite", "not one of stop, warn"),
])
def test_bad_experiment_keys(tmp_path, probe, experiment, key, message):
    with pytest.raises(ScenarioError, match=rf"experiment\.{key}.*{message}"):
        load_scenario(write_scenario(tmp_path / "s.toml", experiment=experiment, instances={"p": (probe, {})}))
