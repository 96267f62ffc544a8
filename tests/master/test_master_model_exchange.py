"""Model Exchange FMUs in the master (vsj_cosim.fmi.model_exchange): our C test FMUs BallME (FMI 2.0) and
Ball3ME (FMI 3.0), a bouncing ball with a state event per impact, and LagME (FMI 2.0), a first-order lag with a
time event and a step event, run as scenario instances and by `vsj-cosim run X.fmu`; checked against
fmpy.simulate_fmu(fmi_type="ModelExchange") and against the closed forms (the ball's impact times, the lag's
exact discretization), alone and connected to co-simulation FMUs."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus_src.testfmus import build_test_fmu, probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from tolerances import bound
from vsj_cosim.cli import main
from vsj_cosim.errors import ScenarioError, SimulationError
from vsj_cosim.fmi import fmus
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario

G, E, H0 = 9.81, 0.7, 1.0  # the ball's defaults (tests/fmus_src/BallME/ball_model.h)
RTOL, ATOL = 1e-8, 1e-10
# CVODE locates a root of an event indicator to about 100 unit roundoffs of t (its rootfinding tolerance);
# 1e-12 s is a generous bound at t <= 2 s.
CVODE_ROOT_TOL = 1e-12


@pytest.fixture(scope="module")
def balls(tmp_path_factory):
    out = tmp_path_factory.mktemp("balls")
    return {2: build_test_fmu("BallME", out), 3: build_test_fmu("Ball3ME", out)}


@pytest.fixture(scope="module")
def lag(tmp_path_factory):
    return build_test_fmu("LagME", tmp_path_factory.mktemp("lagme"))


def _with_solver(path, inst: str, line: str):
    path.write_text(path.read_text().replace(f"[instances.{inst}]\n", f"[instances.{inst}]\n{line}\n", 1))
    return path


def ball_closed_form(t: np.ndarray, e: float = E) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """h, v and the impacts so far at times t: free fall from H0, then parabolas between the impacts, each
    rebound e times the speed of the impact before it."""
    impacts = [math.sqrt(2 * H0 / G)]
    w = [e * G * impacts[0]]  # rebound speed after impact i
    # the impacts accumulate at t1 (1 + e) / (1 - e) (then the ball rests): this oracle covers runs ending before
    assert impacts[0] * (1 + e) / (1 - e) > t[-1], "the run reaches the ball's rest: not covered by this oracle"
    while impacts[-1] < t[-1]:
        impacts.append(impacts[-1] + 2 * w[-1] / G)
        w.append(e * w[-1])
    n = np.searchsorted(np.array(impacts), t, side="right")
    h, v = np.empty_like(t), np.empty_like(t)
    before = n == 0
    h[before], v[before] = H0 - G * t[before] ** 2 / 2, -G * t[before]
    ti = np.array(impacts)[np.maximum(n - 1, 0)]
    wi = np.array(w)[np.maximum(n - 1, 0)]
    dt = t - ti
    h[~before] = (wi * dt - G * dt ** 2 / 2)[~before]
    v[~before] = (wi - G * dt)[~before]
    return h, v, n


@pytest.mark.parametrize("version", [2, 3])
def test_the_ball_matches_fmpy_and_its_closed_form(tmp_path, balls, version):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=2.0, step=0.01),
                       instances={"ball": (balls[version], {})})
    _with_solver(f, "ball", f"solver = {{ rtol = {RTOL}, atol = {ATOL} }}")
    notes: list[str] = []
    res = run_scenario(load_scenario(f), log=notes.append)  # engine "c" asked: the Python loop steps it
    assert res.status == "complete" and res.engine == "python"
    assert any("Model Exchange integrator of ball" in n for n in notes)
    ref = simulate_fmu(str(balls[version]), fmi_type="ModelExchange", relative_tolerance=RTOL, output_interval=0.01,
                       record_events=False)
    np.testing.assert_allclose(res.time, ref["time"], rtol=0, atol=1e-12)
    # the criterion; both run CVODE on the same FMU, so they agree far closer in fact
    for v in ("h", "v"):
        assert np.max(np.abs(res.values[f"ball.{v}"] - ref[v])) < 1e-4, v
    np.testing.assert_array_equal(res.values["ball.bounces"], ref["bounces"])
    h, v, n = ball_closed_form(res.time)
    assert n[-1] == 4  # impacts at 0.452, 1.084, 1.526, 1.836 s
    np.testing.assert_array_equal(res.values["ball.bounces"], n)
    # the global error of a tolerance-controlled integrator, plus an impact located CVODE_ROOT_TOL late or
    # early shifting the rest by that time times the largest slope
    assert np.max(np.abs(res.values["ball.h"] - h)) <= bound(h, (RTOL,), 1.0, res.time, CVODE_ROOT_TOL)
    assert np.max(np.abs(res.values["ball.v"] - v)) <= bound(v, (RTOL,), 1.0, res.time, CVODE_ROOT_TOL) + G * CVODE_ROOT_TOL


def test_the_lag_driven_by_a_cs_signal_keeps_its_time_and_step_events(tmp_path, lag):
    """ME instance fed by a CS instance (VSJSignal, a step at 0.2 s): the exact discretization of tau y' = k u - y
    over each communication step (u held), k stepping from 1 to 2 at the time event t_switch = 0.5 s, and latched
    set by the step event of the first completed integrator step with y above the threshold."""
    fmus.build(["VSJSignal"], log=lambda _m: None)
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"sig": ("VSJSignal", {"mode": "step", "offset": 0.0, "stepHeight": 0.4,
                                                        "stepTime": 0.2}),
                                  "lag": (lag, {"tau": 0.1, "t_switch": 0.5, "k_after": 2.0, "threshold": 0.5})},
                       connections=[("sig.y", "lag.u")], record=["sig.y", "lag.u", "lag.y", "lag.k", "lag.latched"])
    _with_solver(f, "lag", f"solver = {{ rtol = {RTOL}, atol = {ATOL} }}")
    res = run_scenario(load_scenario(f), engine="python")
    u, t = res.values["lag.u"], res.time
    assert u.max() == 0.4 and u[0] == 0.0
    a = math.exp(-0.01 / 0.1)
    y = np.zeros_like(t)
    for k in range(len(t) - 1):
        gain = 2.0 if t[k] >= 0.5 - 1e-12 else 1.0
        y[k + 1] = a * y[k] + (1 - a) * gain * u[k + 1]
    limit = bound(y, (RTOL,), 1.0)
    assert np.max(np.abs(res.values["lag.y"] - y)) <= limit
    np.testing.assert_array_equal(res.values["lag.k"], np.where(t >= 0.5 - 1e-12, 2.0, 1.0))
    above = res.values["lag.y"] > 0.5
    assert above.any() and not above[t < 0.5].any()  # 0.4 < 0.5: only the doubled gain lifts it above
    assert np.min(np.abs(y - 0.5)) > limit  # no row so close to the threshold that the bound could flip it
    np.testing.assert_array_equal(res.values["lag.latched"], np.maximum.accumulate(above))


def test_an_me_output_feeds_a_cs_fmu(tmp_path, balls, probe):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"feed": (probe, {}), "ball": (balls[2], {})},
                       connections=[("ball.h", "feed.u_real")], record=["ball.h", "feed.y_real"])
    res = run_scenario(load_scenario(f), engine="python")
    assert res.order == ["ball", "feed"]  # from the connection graph: the probe reads the newest h
    np.testing.assert_array_equal(res.values["feed.y_real"], res.values["ball.h"])
    assert res.values["ball.h"].min() < 0.1  # the ball did fall (and bounce) within the run


def test_an_fmu_asking_to_terminate_ends_the_run(tmp_path, balls):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=2.0, step=0.01),
                       instances={"ball": (balls[2], {"max_bounces": 2})})
    res = run_scenario(load_scenario(f), log=lambda _m: None)
    assert res.status == "terminated" and res.status_instance == "ball"
    second = math.sqrt(2 * H0 / G) * (1 + 2 * E)  # the second impact
    assert res.values["ball.bounces"][-1] == 2
    assert res.time[-1] == pytest.approx(math.ceil(second / 0.01) * 0.01, abs=1e-9)  # the end of its step


def test_run_fmu_on_an_me_only_fmu_matches_fmpy(tmp_path, balls, capsys):
    out = tmp_path / "out"
    assert main(["run", str(balls[2]), "--no-plot", "--out", str(out)]) == 0
    said = capsys.readouterr()
    assert "engine: python (pure-Python stepping loop): the compiled loop cannot call the Model Exchange " \
           "integrator of BallME" in said.out
    # the DefaultExperiment's tolerance, and fmpy's max step: (stop - start) / 50
    assert "BallME: Model Exchange, CVODE (BDF, root finding), rtol 1e-06, atol rtol x nominal, max step 0.04 s" \
        in said.out
    assert "note:" not in said.err  # said once, in the header
    rows = list(csv.reader((out / "results.csv").open()))
    names = [h.rsplit(" [", 1)[0] for h in rows[0]]
    values = {n: np.array([float(r[j]) for r in rows[1:]]) for j, n in enumerate(names)}
    # the DefaultExperiment (0 .. 2 s, step 0.01 s, tolerance 1e-6) for both
    ref = simulate_fmu(str(balls[2]), fmi_type="ModelExchange", output_interval=0.01, record_events=False)
    np.testing.assert_allclose(values["time"], ref["time"], atol=1e-12)
    for v in ("h", "v"):
        assert np.max(np.abs(values[f"BallME.{v}"] - ref[v])) < 1e-4, v


@pytest.mark.parametrize("line, key, says", [
    ('interface = "CS"', "instances.ball.interface", "no CoSimulation interface"),
    ('interface = "me"', "instances.ball.interface", 'expected "CS" or "ME"'),
    ('solver = { name = "euler" }', "instances.ball.solver.name", "unknown solver 'euler'"),
    ("solver = { rtol = 2.0 }", "instances.ball.solver.rtol", "between 0 and 1"),
    ("solver = { atol = -1e-9 }", "instances.ball.solver.atol", "positive"),
    ("solver = { rtol = 1e-6, order = 5 }", "instances.ball.solver.order", "unknown key"),
])
def test_bad_interface_and_solver_keys_are_errors_naming_the_key(tmp_path, balls, line, key, says):
    f = _with_solver(write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                                    instances={"ball": (balls[2], {})}), "ball", line)
    with pytest.raises(ScenarioError) as err:
        load_scenario(f)
    assert key in str(err.value) and says in str(err.value)


def test_a_solver_on_a_cs_instance_is_an_error(tmp_path, probe):
    f = _with_solver(write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                                    instances={"p": (probe, {})}), "p", "solver = { rtol = 1e-6 }")
    with pytest.raises(ScenarioError, match="for Model Exchange instances"):
        load_scenario(f)
    f = _with_solver(write_scenario(tmp_path / "t.toml", experiment=dict(stop_time=1.0, step=0.01),
                                    instances={"p": (probe, {})}), "p", 'interface = "ME"')
    with pytest.raises(ScenarioError, match="no ModelExchange interface"):
        load_scenario(f)


@pytest.fixture(scope="module")
def vdp(tmp_path_factory):
    return build_test_fmu("VanDerPol2", tmp_path_factory.mktemp("vdp"))


def test_an_fmu_with_both_interfaces_keeps_cs_unless_me_is_asked_for(tmp_path, vdp):
    """VanDerPol2 declares both: CS by default (its own RK4, the compiled loop), ME with interface = "ME"
    (CVODE, the Python loop); both against a separate scipy solve of the same equations, and ME against fmpy."""
    from scipy.integrate import solve_ivp

    mu, stop, step = 1.0, 10.0, 0.01
    t = np.linspace(0.0, stop, 1001)
    oracle_tol = 1e-11
    oracle = solve_ivp(lambda _t, x: [x[1], mu * (1 - x[0] ** 2) * x[1] - x[0]], (0.0, stop), [2.0, 0.0],
                       method="DOP853", rtol=oracle_tol, atol=oracle_tol, t_eval=t).y
    f = write_scenario(tmp_path / "cs.toml", experiment=dict(stop_time=stop, step=step),
                       instances={"vdp": (vdp, {"mu": mu})})
    cs = run_scenario(load_scenario(f), engine="c")
    assert cs.engine == "c"
    # classic RK4 at 1e-4 s: a local error of order (1e-4)^5 per substep, far below the oracle's own bound
    for j, v in enumerate(("x0", "x1")):
        assert np.max(np.abs(cs.values[f"vdp.{v}"] - oracle[j])) <= bound(oracle[j], (oracle_tol,), 1.0), v
    _with_solver(f, "vdp", f'interface = "ME"\nsolver = {{ rtol = {RTOL}, atol = {ATOL} }}')
    me = run_scenario(load_scenario(f), engine="c", log=lambda _m: None)
    assert me.engine == "python"
    for j, v in enumerate(("x0", "x1")):
        assert np.max(np.abs(me.values[f"vdp.{v}"] - oracle[j])) <= bound(oracle[j], (RTOL, oracle_tol), 1.0), v
    ref = simulate_fmu(str(vdp), fmi_type="ModelExchange", relative_tolerance=RTOL, output_interval=step,
                       stop_time=stop, start_values={"mu": mu}, record_events=False)
    for v in ("x0", "x1"):
        assert np.max(np.abs(me.values[f"vdp.{v}"] - ref[v])) < 1e-4, v


def test_the_resolved_scenario_keeps_the_interface_and_solver(tmp_path, vdp):
    from vsj_cosim.output.results import write_resolved

    f = _with_solver(write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                                    instances={"vdp": (vdp, {})}), "vdp", 'interface = "ME"\nsolver = { rtol = 1e-7 }')
    sc = load_scenario(f)
    write_resolved(tmp_path / "resolved.toml", sc)
    again = load_scenario(tmp_path / "resolved.toml")
    assert again.system.instances["vdp"].interface == "ME" and again.system.instances["vdp"].solver.rtol == 1e-7
    cs = load_scenario(write_scenario(tmp_path / "cs.toml", experiment=dict(stop_time=1.0, step=0.01),
                                      instances={"vdp": (vdp, {})}))
    assert cs.system.instances["vdp"].interface == "CS" and cs.system.instances["vdp"].solver is None


def test_an_integrator_failure_stops_the_run_with_the_reason(tmp_path, lag):
    """k_after = 1e308 makes the derivative overflow to Inf at the time event: CVODE cannot take a step."""
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"lag": (lag, {"u": 1.0, "k_after": 1e308})})
    with pytest.raises(SimulationError) as err:
        run_scenario(load_scenario(f), log=lambda _m: None)
    assert err.value.instance == "lag" and err.value.function == "CVode" and err.value.time == pytest.approx(0.5)
    assert "CVODE failed between t = 0.5 s and 0.51 s" in str(err.value)
    assert err.value.partial.status == "error" and err.value.partial.time[-1] == pytest.approx(0.5)


def test_a_sweep_over_an_me_instance_runs_every_combination(tmp_path, balls):
    """A sweep in local worker processes: each combination's ME instance is new (never kept for the next one),
    and each run's impact count is the closed form's for its restitution coefficient."""
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=2.0, step=0.01),
                       instances={"ball": (balls[2], {})})
    # e >= 0.7: the impacts accumulate after 2 s (ball_closed_form)
    f.write_text(f.read_text() + '[sweep]\nparameters = { "ball.e" = [0.7, 0.75, 0.8] }\n')
    out = tmp_path / "out"
    assert main(["run", str(f), "--no-plot", "--jobs", "2", "--out", str(out)]) == 0
    for e in (0.7, 0.75, 0.8):
        rows = list(csv.reader((out / f"e_{e}" / "results.csv").open()))
        names = [h.rsplit(" [", 1)[0] for h in rows[0]]
        t = np.array([float(r[names.index("time")]) for r in rows[1:]])
        bounces = np.array([float(r[names.index("ball.bounces")]) for r in rows[1:]])
        np.testing.assert_array_equal(bounces, ball_closed_form(t, e)[2], err_msg=f"e = {e}")
