"""The master runs FMUs made by an independent tool (pythonfmu, from PyPI), compared with fmpy.simulate_fmu."""
from __future__ import annotations

import math
from pathlib import Path

import fmpy
import numpy as np

from scenario_files import write_scenario
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario


def test_pythonfmu_alone_matches_fmpy_simulate(lag_fmu: Path, tmp_path: Path):
    sc_file = write_scenario(tmp_path / "lag.toml", name="lag", record=["lag.y", "lag.u"],
                             experiment=dict(stop_time=1.0, step=0.01),
                             instances={"lag": (lag_fmu, {"u": 2.0, "tau": 0.25})})
    result = run_scenario(load_scenario(sc_file))
    ref = fmpy.simulate_fmu(str(lag_fmu), stop_time=1.0, step_size=0.01, output_interval=0.01,
                            start_values={"u": 2.0, "tau": 0.25}, output=["y"])
    assert len(result.time) == len(ref) == 101
    np.testing.assert_allclose(result.time, ref["time"], atol=1e-12)
    np.testing.assert_allclose(result.values["lag.y"], ref["y"], rtol=1e-12, atol=1e-14)
    # and both follow the closed form of the lag with a held input
    np.testing.assert_allclose(result.values["lag.y"], 2.0 * (1.0 - np.exp(-result.time / 0.25)), rtol=1e-9)


def test_pythonfmu_wired_to_our_signal_fmu(lag_fmu: Path, tmp_path: Path):
    """VSJSignal (ours, C) -> Lag (pythonfmu): the wired input equals fmpy's run with that input as a start value."""
    sc_file = write_scenario(tmp_path / "wired.toml", name="wired", record=["lag.y", "src.y"],
                             experiment=dict(stop_time=0.5, step=0.005),
                             instances={"src": ("VSJSignal", {"mode": 1, "offset": -1.5}),
                                        "lag": (lag_fmu, {"tau": 0.1})},
                             connections=[("src.y", "lag.u")])
    result = run_scenario(load_scenario(sc_file))
    ref = fmpy.simulate_fmu(str(lag_fmu), stop_time=0.5, step_size=0.005, output_interval=0.005,
                            start_values={"u": -1.5, "tau": 0.1}, output=["y"])
    np.testing.assert_allclose(result.values["src.y"], -1.5)
    np.testing.assert_allclose(result.values["lag.y"], ref["y"], rtol=1e-12, atol=1e-14)
    assert math.isclose(result.values["lag.y"][-1], -1.5 * (1 - math.exp(-5.0)), rel_tol=1e-9)
