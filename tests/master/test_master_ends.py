"""How a run ends, on the C test FMU tests/fmus_src/Probe (both backends, each against fmpy.simulate_fmu):
an FMU error stops it (exit 1, rows kept); fmi2Discard + fmi2Terminated ends it normally as "terminated";
a NaN output stops it naming instance, variable and time, unless experiment.on_nonfinite = "warn"."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.errors import SimulationError
from vsj_cosim.master.run import NonFiniteError, run_scenario
from vsj_cosim.system.scenario import load_scenario

ENGINES = ["c", "python"]


def scenario(tmp_path: Path, probe: Path, **params):
    f = write_scenario(tmp_path / "probe.toml", record=["p.ramp", "p.y_real"],
                       experiment=dict(stop_time=1.0, step=0.1), instances={"p": (probe, params)})
    return load_scenario(f)


@pytest.mark.parametrize("engine", ENGINES)
def test_an_fmu_error_stops_the_run_and_keeps_the_rows(tmp_path, probe, engine):
    with pytest.raises(SimulationError) as info:
        run_scenario(scenario(tmp_path, probe, fail_time=0.35), log=lambda _m: None, engine=engine)
    err = info.value
    assert err.instance == "p" and err.function == "fmi2DoStep" and err.status == 3
    assert "deliberate failure" in str(err) and "t = 0.3 " in str(err)
    part = err.partial
    assert part.status == "error" and not part.complete and part.status_instance == "p"
    np.testing.assert_array_equal(part.values["p.ramp"], 0.1 * np.arange(4))


@pytest.mark.parametrize("engine", ENGINES)
def test_discard_with_terminated_ends_the_run_as_fmpy_does(tmp_path, probe, engine):
    notes: list[str] = []
    res = run_scenario(scenario(tmp_path, probe, terminate_time=0.55), log=notes.append, engine=engine)
    ref = simulate_fmu(str(probe), stop_time=1.0, output_interval=0.1, start_values={"terminate_time": 0.55},
                       output=["ramp"])
    assert res.status == "terminated" and res.complete and res.status_instance == "p"
    assert res.status_time == 0.5 and any("ended the run" in n for n in notes)
    # fmpy: rows at 0 .. 0.5, then one more at fmi2LastSuccessfulTime (0.5) with the values after the Discard
    np.testing.assert_array_equal(res.time, ref["time"])
    np.testing.assert_array_equal(res.values["p.ramp"], ref["ramp"])


@pytest.mark.parametrize("engine", ENGINES)
def test_a_nan_output_stops_the_run_naming_variable_and_time(tmp_path, probe, engine):
    with pytest.raises(NonFiniteError) as info:
        run_scenario(scenario(tmp_path, probe, nan_time=0.35), log=lambda _m: None, engine=engine)
    err = info.value
    ref = simulate_fmu(str(probe), stop_time=1.0, output_interval=0.1, start_values={"nan_time": 0.35},
                       output=["ramp"])
    first_nan = ref["time"][np.isnan(ref["ramp"])][0]
    assert err.variable == "p.ramp" and err.instance == "p" and err.time == first_nan
    assert "p.ramp is not finite at t = 0.4" in str(err)
    part = err.partial
    assert part.status == "error" and len(part.time) == 5  # rows 0 .. 0.4, the NaN row last
    np.testing.assert_array_equal(part.values["p.ramp"], ref["ramp"][:5])


@pytest.mark.parametrize("engine", ENGINES)
def test_on_nonfinite_warn_carries_on(tmp_path, probe, engine):
    f = write_scenario(tmp_path / "warn.toml", record=["p.ramp"], instances={"p": (probe, {"nan_time": 0.35})},
                       experiment=dict(stop_time=1.0, step=0.1, on_nonfinite="warn"))
    said: list[str] = []
    res = run_scenario(load_scenario(f), log=said.append, engine=engine)
    assert res.status == "complete" and len(res.time) == 11 and np.isnan(res.values["p.ramp"][-1])
    assert res.warnings == 1 and any("p.ramp is not finite from t = 0.4" in s for s in said)


def test_pythonfmu_failure_is_a_termination_as_in_fmpy(tmp_path, failer_fmu):
    """pythonfmu answers a failed do_step with fmi2Discard and fmi2Terminated = true: fmpy, and the FMI 2.0
    standard, end the run there normally; so does the master."""
    f = write_scenario(tmp_path / "fail.toml", record=["boom.y"], experiment=dict(stop_time=1.0, step=0.01),
                       instances={"boom": (failer_fmu, {"fail_time": 0.05})})
    res = run_scenario(load_scenario(f), log=lambda _m: None)
    ref = simulate_fmu(str(failer_fmu), stop_time=1.0, output_interval=0.01, start_values={"fail_time": 0.05})
    assert res.status == "terminated"
    np.testing.assert_array_equal(res.time, ref["time"])
    np.testing.assert_array_equal(res.values["boom.y"], ref["y"])


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("engine", ENGINES)
def test_the_others_complete_the_step_in_which_an_fmu_ends_the_run(tmp_path, probe, lag_fmu, engine, algorithm):
    """Probe ends the run in the step from 0.5 s (fmi2Discard + fmi2Terminated, its step not taken), pythonfmu's
    Lag (y_k = a y_(k-1) + (1 - a) u, a = exp(-h / tau), exact over each step) reads its ramp. FMI leaves the
    terminating FMU's step incomplete, but the master completes the step for the others (issue 25: the last row held
    the downstream Lag's output of the step before): every row of y, the last included, follows that recursion on
    the ramp it read (Gauss-Seidel: the ramp just fetched, the terminating step's being Probe's final 0.5;
    Jacobi: the ramp of the step's start). Both sides are the same doubles computed the same way in another order,
    so the bound is a few ulps of |y| <= 0.5 (1e-15)."""
    f = write_scenario(tmp_path / "ends.toml", record=["p.ramp", "lag.y"],
                       experiment=dict(stop_time=1.0, step=0.1, algorithm=algorithm),
                       instances={"p": (probe, {"terminate_time": 0.55}), "lag": (lag_fmu, {"tau": 0.5})},
                       connections=[("p.ramp", "lag.u")])
    res = run_scenario(load_scenario(f), log=lambda _m: None, engine=engine)
    assert res.status == "terminated" and res.status_instance == "p" and res.order == ["p", "lag"]
    ramp, y = res.values["p.ramp"], res.values["lag.y"]
    np.testing.assert_array_equal(ramp[:6], res.time[:6])  # Probe's ramp is its time (0.1 + 0.1 + ...)
    assert ramp[6] == ramp[5]  # the last row: Probe as it stopped, at 0.5 s
    a = np.exp(-0.1 / 0.5)
    expected = [0.0]
    for k in range(1, len(ramp)):
        u = ramp[k] if algorithm == "gauss-seidel" else ramp[k - 1]
        expected.append(a * expected[-1] + (1.0 - a) * u)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-15)
    assert y[-1] != y[-2]  # the Lag really took the last step
