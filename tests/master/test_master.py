"""The master: Gauss-Seidel vs Jacobi against closed-form recursions, sampling, status handling, order."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.errors import SimulationError
from vsj_cosim.master.run import plan_order, run_scenario
from vsj_cosim.system.scenario import load_scenario

TAU1, TAU2, H, U = 0.2, 0.3, 0.01, 1.0


def chain(tmp_path: Path, lag: Path, algorithm: str) -> Path:
    return write_scenario(tmp_path / f"chain_{algorithm}.toml", name="chain", record=["a.y", "b.y", "b.u"],
                          experiment=dict(stop_time=0.5, step=H, algorithm=algorithm),
                          instances={"b": (lag, {"tau": TAU2}), "a": (lag, {"tau": TAU1, "u": U})},
                          connections=[("a.y", "b.u")])


def recursion(n: int, jacobi: bool) -> tuple[np.ndarray, np.ndarray]:
    a1, a2 = math.exp(-H / TAU1), math.exp(-H / TAU2)
    y1, y2 = np.zeros(n + 1), np.zeros(n + 1)
    for k in range(n):
        y1[k + 1] = a1 * y1[k] + (1 - a1) * U
        u2 = y1[k] if jacobi else y1[k + 1]   # Jacobi: the output of the previous communication point
        y2[k + 1] = a2 * y2[k] + (1 - a2) * u2
    return y1, y2


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_algorithms_match_their_recursions(tmp_path, lag_fmu, algorithm):
    sc = load_scenario(chain(tmp_path, lag_fmu, algorithm))
    res = run_scenario(sc)
    y1, y2 = recursion(sc.experiment.n_steps, algorithm == "jacobi")
    np.testing.assert_allclose(res.values["a.y"], y1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(res.values["b.y"], y2, rtol=1e-12, atol=1e-15)
    assert res.algorithm == algorithm


def test_gauss_seidel_orders_by_the_graph_and_differs_from_jacobi(tmp_path, lag_fmu):
    gs = load_scenario(chain(tmp_path, lag_fmu, "gauss-seidel"))
    order, reason = plan_order(gs)
    assert order == ["a", "b"], "b is declared first but depends on a"
    assert "connection graph" in reason
    r_gs, r_j = run_scenario(gs), run_scenario(load_scenario(chain(tmp_path, lag_fmu, "jacobi")))
    np.testing.assert_array_equal(r_gs.values["a.y"], r_j.values["a.y"])  # upstream: identical
    # downstream: Jacobi lags by one step, so it is strictly below Gauss-Seidel on the rising response
    assert np.all(r_j.values["b.y"][1:] < r_gs.values["b.y"][1:])


def test_sampling_convention(tmp_path, lag_fmu):
    sc = load_scenario(chain(tmp_path, lag_fmu, "gauss-seidel"), ["experiment.start_time=0.2",
                                                                   "experiment.stop_time=0.3"])
    res = run_scenario(sc)
    assert len(res.time) == sc.experiment.n_steps + 1 == 11
    np.testing.assert_allclose(res.time, 0.2 + H * np.arange(11), atol=1e-12)
    assert res.values["a.y"][0] == 0.0  # row 0 is right after initialization, before any step
    assert res.units["a.y"] == ""       # pythonfmu declares no unit


def test_feedback_loop_is_broken_at_the_first_declared_instance(tmp_path, lag_fmu):
    f = write_scenario(tmp_path / "loop.toml", experiment=dict(stop_time=0.1, step=0.01),
                       instances={"p": (lag_fmu, {}), "q": (lag_fmu, {})}, connections=[("q.y", "p.u"), ("p.y", "q.u")])
    order, reason = plan_order(load_scenario(f))
    assert order == ["p", "q"] and "broken at p" in reason


def test_fmi2_error_stops_the_run_and_keeps_the_recorded_rows(tmp_path, probe):
    f = write_scenario(tmp_path / "fail.toml", record=["boom.ramp"], experiment=dict(stop_time=1.0, step=0.01),
                       instances={"boom": (probe, {"fail_time": 0.05})})
    with pytest.raises(SimulationError) as info:
        run_scenario(load_scenario(f), log=lambda _m: None)
    err = info.value
    assert err.instance == "boom" and err.function == "fmi2DoStep"
    assert err.status >= 2 and math.isclose(err.time, 0.05, abs_tol=1e-9)
    assert "deliberate failure" in str(err) and "t = 0.05" in str(err)
    part = err.partial
    assert part is not None and not part.complete
    np.testing.assert_allclose(part.time, [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], atol=1e-12)
    np.testing.assert_allclose(part.values["boom.ramp"], part.time, atol=1e-12)


def test_plant_initialization_error_reports_the_fmu_message(tmp_path, plant_fmu):
    # theta_R_start lies within its declared 75-235 deg but outside the 120-190 deg crank stops: the FMU rejects it
    f = write_scenario(tmp_path / "bad_init.toml", experiment=dict(stop_time=0.01, step=0.001),
                       instances={"plant": ("VSJPlant", {"theta_R_start": 1.8})})
    with pytest.raises(SimulationError) as info:
        run_scenario(load_scenario(f), log=lambda _m: None)
    assert info.value.instance == "plant"
    assert "theta_R" in str(info.value) and "[Error]" in str(info.value)


def test_fmu_warnings_are_logged_and_the_run_continues(tmp_path, warner_fmu):
    f = write_scenario(tmp_path / "warn.toml", experiment=dict(stop_time=0.05, step=0.01),
                       instances={"w": (warner_fmu, {})})
    messages: list[str] = []
    res = run_scenario(load_scenario(f), log=messages.append)
    assert res.complete and len(res.time) == 6
    assert any("w" in m and "deliberate warning" in m and m.startswith("warning:") for m in messages), messages


@pytest.mark.parametrize("engine", ["c", "python"])
def test_a_percent_n_in_an_fmu_message_is_shown_not_formatted(tmp_path, probe, engine):
    """Issue 25's probe: an FMU whose message holds "%n" crashed the master (fmpy's logger proxy formats it and
    %n writes through a pointer nobody passed). The master's own proxy (fmi/logproxy.c) shows such a message as
    it stands; an ordinary message is still formatted."""
    f = write_scenario(tmp_path / "n.toml", experiment=dict(stop_time=0.02, step=0.01),
                       instances={"p": (probe, {"u_str": "log:wrote %n bytes %s%n%d"})})
    messages: list[str] = []
    res = run_scenario(load_scenario(f), log=messages.append, engine=engine)
    assert res.complete
    assert any("wrote %n bytes %s%n%d" in m for m in messages), messages
    g = write_scenario(tmp_path / "ok.toml", experiment=dict(stop_time=0.01, step=0.01),
                       instances={"p": (probe, {"fail_time": 0.005})})
    with pytest.raises(SimulationError, match="deliberate failure: fail_time reached"):  # "%s" formatted
        run_scenario(load_scenario(g), log=lambda _m: None, engine=engine)
