"""`vsj-cosim fit`: it recovers hidden parameters from recordings made here with seeded noise -- a
third-party FMU (pythonfmu Lag, against its closed form) and the joint (rated_step with hidden drive
inertia and clamp friction) -- within 3 standard errors, with standard errors that match an independent
computation; it flags what the data cannot identify; bad recordings exit 2 naming the file and column."""
from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from page_tables import draw_under_node, read_page
from vsj_cosim.cli.app import main
from vsj_cosim.cli.commands.common import load
from vsj_cosim.master.run import run_scenario
from vsj_cosim.study.recording import noise_scale

H, T_END, TAU_TRUE, SIGMA = 0.005, 2.0, 0.12, 0.01


def lag_scenario(path: Path, lag_fmu: Path, tau: float = 0.5) -> Path:
    path.write_text(f"""
name = "lag_fit"
record = ["lag.y"]
[experiment]
stop_time = {T_END!r}
step = {H!r}
[instances.lag]
fmu = "{lag_fmu}"
parameters = {{ u = 0.0, tau = {tau!r} }}
""")
    return path


def lag_input(t: np.ndarray) -> np.ndarray:
    """A staircase with a few levels: excites the lag at several times (u held between the rows)."""
    return np.select([t < 0.3, t < 0.9, t < 1.4], [0.0, 2.0, -1.0], 1.0)


def lag_closed_form(t: np.ndarray, u: np.ndarray, tau: float) -> np.ndarray:
    """Lag's exact discretization (pythonfmu_models.LAG): y_{k+1} = a y_k + (1 - a) u_k, a = exp(-h/tau),
    u_k the value set before step k (the input table's value at t_k)."""
    a = math.exp(-H / tau)
    y = np.zeros_like(t)
    for k in range(t.size - 1):
        y[k + 1] = a * y[k] + (1.0 - a) * u[k]
    return y


def write_csv(path: Path, columns: dict[str, np.ndarray], time_header: str = "time") -> Path:
    names = list(columns)
    rows = [",".join([time_header, *names[1:]])]
    for k in range(columns[names[0]].size):
        rows.append(",".join(repr(float(columns[n][k])) for n in names))
    path.write_text("\n".join(rows) + "\n")
    return path


def lag_recording(path: Path, seed: int = 1, shift: float = 0.0) -> Path:
    t = np.arange(int(round(T_END / H)) + 1) * H
    u = lag_input(t)
    y = lag_closed_form(t, u, TAU_TRUE) + np.random.default_rng(seed).normal(0.0, SIGMA, t.size)
    return write_csv(path, {"time": t + shift, "lag.u": u, "y_meas": y})


def fit_json(out: Path) -> dict:
    return json.loads((out / "fit.json").read_text())


def test_fit_recovers_the_time_constant_of_a_pythonfmu_lag(lag_fmu, tmp_path, capsys):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    data = lag_recording(tmp_path / "rec.csv")
    out = tmp_path / "out"
    code = main(["fit", str(sc), "--data", str(data), "--estimate", "lag.tau=0.01:10:log", "--drive", "lag.u",
                 "--match", "lag.y=y_meas", "--noise", f"y_meas={SIGMA!r}", "--jobs", "2", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    est = fit_json(out)["estimates"]["lag.tau"]
    tau, se = est["value"], est["stderr"]
    assert abs(tau - TAU_TRUE) < 3 * se and se < 0.1 * TAU_TRUE, est
    # Independent standard error: the closed form's sensitivity dy/dtau (central difference, 1e-6 relative:
    # its error is far below the tolerance), the residual variance at the fit, s^2 (J^T J)^-1. The fit's
    # Jacobian is a forward difference of 1e-3 of ln(1000) on the log scale (0.7 % of tau): its truncation
    # error is of that order, so 2 % covers it.
    t = np.arange(int(round(T_END / H)) + 1) * H
    u = lag_input(t)
    d = 1e-6 * tau
    dy = (lag_closed_form(t, u, tau + d) - lag_closed_form(t, u, tau - d)) / (2 * d)
    rec = np.loadtxt(data, delimiter=",", skiprows=1)[:, 2]
    r = lag_closed_form(t, u, tau) - rec
    s2 = float(r @ r) / (t.size - 1)
    assert se == pytest.approx(math.sqrt(s2 / float(dy @ dy)), rel=0.02)
    lo, hi = est["ci95"]
    assert lo < tau < hi and math.isclose(math.log(hi / tau), math.log(tau / lo), rel_tol=1e-9)  # geometric (log)
    # The fitted scenario carries the estimate (repr: the very float) for the original wiring.
    assert f"tau = {tau!r}" in (out / "lag_fit_fitted.toml").read_text()
    assert (out / "fit.png").stat().st_size > 1000
    # The page: the estimate as fit.json has it, and the fitted curve is the closed form at the estimate (401
    # samples, below the page's decimation: every one; 9 significant digits: within 5e-9 relative, plus the
    # closed form's own rounding near y = 0), the residual the fit less the recording
    page = read_page(out / "report.html")
    (row,) = page.table("estimates").body()
    assert row[0].text == "lag.tau" and row[1].text == repr(tau) and row[2].text == f"{se:.3g}"
    curves, residuals = page.charts()
    recorded, fitted = curves["series"]
    np.testing.assert_allclose(recorded["y"], rec, rtol=5e-9, atol=1e-15)
    np.testing.assert_allclose(fitted["y"], lag_closed_form(t, u, tau), rtol=5e-9, atol=1e-12)
    # the difference of two values of |y| < 2.5 each rounded to 9 digits: within 2 x 2.5 x 5e-9 = 2.5e-8
    np.testing.assert_allclose(residuals["series"][0]["y"], np.array(fitted["y"]) - np.array(recorded["y"]),
                               rtol=5e-9, atol=2.5e-8)
    assert residuals["series"][1]["y"][0] == pytest.approx(2 * SIGMA)
    out_node = draw_under_node(page)
    assert out_node is None or "error" not in out_node, out_node


def test_fit_interpolates_a_recording_off_the_grid_and_says_so(lag_fmu, tmp_path, capsys):
    """Times shifted by 40 % of a step: the simulation is interpolated linearly onto them (the input is
    shifted with them, so the recorded response is the same function of the recorded time)."""
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    t = np.arange(1, int(round(T_END / H))) * H - 0.4 * H
    rec = write_csv(tmp_path / "rec.csv", {"time": t, "y_meas": np.interp(
        t, np.arange(int(round(T_END / H)) + 1) * H,
        lag_closed_form(np.arange(int(round(T_END / H)) + 1) * H, np.ones(int(round(T_END / H)) + 1), TAU_TRUE))})
    code = main(["fit", str(sc), "--set", "lag.u=1.0", "--data", str(rec), "--estimate", "lag.tau=0.01:10:log",
                 "--match", "lag.y=y_meas", "--noise", "y_meas=0.01", "--start", "lag.tau=2.0", "--jobs", "1",
                 "--out", str(tmp_path / "o")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "interpolated linearly" in captured.out
    result = fit_json(tmp_path / "o")
    assert any("interpolated" in n for n in result["notes"])
    assert result["estimates"]["lag.tau"]["start"] == 2.0  # --start, not the scenario's 0.5
    # Noiseless data made by the same interpolation of the exact response: the fit is exact to the
    # optimizer's tolerance; 1e-6 relative is far above it and far below any systematic error worth noting.
    assert result["estimates"]["lag.tau"]["value"] == pytest.approx(TAU_TRUE, rel=1e-6)


def test_fit_warns_when_two_parameters_cannot_be_told_apart(lag_fmu, tmp_path, capsys):
    """Two lags in series, both time constants estimated: a chain of lags commutes, so from the chain's output
    the data determine little more than tau_a + tau_b, and at the symmetric optimum tau_a = tau_b the two
    Jacobian columns are all but equal. fit must warn (|correlation| > 0.95 or a singular direction), and
    report standard errors far larger than the estimates instead of pretending precision."""
    sc = tmp_path / "two.toml"
    sc.write_text(f"""
name = "two_lags"
record = ["b.y"]
[experiment]
stop_time = {T_END!r}
step = {H!r}
[instances.a]
fmu = "{lag_fmu}"
parameters = {{ u = 0.0, tau = 0.3 }}
[instances.b]
fmu = "{lag_fmu}"
parameters = {{ u = 0.0, tau = 0.05 }}
[[connections]]
from = "a.y"
to = "b.u"
""")
    t = np.arange(int(round(T_END / H)) + 1) * H
    u = lag_input(t)
    y = lag_closed_form(t, lag_closed_form(t, u, 0.1), 0.1) + np.random.default_rng(2).normal(0.0, SIGMA, t.size)
    rec = write_csv(tmp_path / "rec.csv", {"time": t, "a.u": u, "y_meas": y})
    out = tmp_path / "o"
    code = main(["fit", str(sc), "--data", str(rec), "--drive", "a.u", "--match", "b.y=y_meas", "--noise",
                 f"y_meas={SIGMA!r}", "--estimate", "a.tau=0.01:1:log", "--estimate", "b.tau=0.01:1:log",
                 "--jobs", "2", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = fit_json(out)
    assert any("correlated" in w or "cannot identify" in w for w in result["warnings"]), result["warnings"]
    assert "warning:" in captured.err
    assert read_page(out / "report.html").items["warnings"] == result["warnings"]  # each one on the page
    for est in result["estimates"].values():
        assert est["stderr"] is None or est["stderr"] > est["value"], est  # None: infinite in JSON


# ------------------------------------------------------------------------------------------- the joint


def joint_recording(path: Path, hidden: dict[str, float], seed: int, stop: float = 0.8,
                    noise: float = 1e-4) -> Path:
    """rated_step run here with hidden plant values: the applied motor torque (row k: the value of the step
    from t_k, i.e. the recorded input one row later) and the crank angle with seeded Gaussian noise."""
    sc = load("rated_step", [f"experiment.stop_time={stop!r}"], quiet=True)
    sc = sc.with_system(instances={n: dataclasses.replace(s, parameters=dict(s.parameters))
                                   for n, s in sc.system.instances.items()}).with_experiment(record=["plant.tau_R", "plant.theta_R"])
    sc.system.instances["plant"].parameters.update(hidden)
    res = run_scenario(sc, log=lambda _m: None)
    tau = res.values["plant.tau_R"]
    theta = res.values["plant.theta_R"] + np.random.default_rng(seed).normal(0.0, noise, res.time.size)
    return write_csv(path, {"time": res.time, "plant.tau_R [N.m]": np.append(tau[1:], tau[-1]),
                            "theta_R [rad]": theta}, time_header="time [s]")


def test_fit_recovers_hidden_drive_inertia_and_clamp_friction_of_the_joint(tmp_path, capsys):
    """The issue's criterion: from a noisy rated_step recording with hidden drive inertia and clamp friction,
    both within 3 standard errors, each standard error under 10 % of the value. The start is the FMU's
    defaults (3e-6 kg.m2, 0.1): 33 % and 30 % away. The noise scale is estimated from the recording."""
    hidden = {"adjMotor.J": 4.5e-6, "clamp.f": 0.13}
    data = joint_recording(tmp_path / "rec.csv", hidden, seed=11)
    out = tmp_path / "out"
    code = main(["fit", "rated_step", "--stop-time", "0.8", "--data", str(data), "--drive", "plant.tau_R",
                 "--match", "plant.theta_R=theta_R", "--estimate", "plant.adjMotor.J=1e-7:1e-4:log",
                 "--estimate", "plant.clamp.f=0.01:0.5:log", "--jobs", "2", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    result = fit_json(out)
    for key, true in hidden.items():
        est = result["estimates"][f"plant.{key}"]
        assert abs(est["value"] - true) < 3 * est["stderr"], (key, est)
        assert est["stderr"] < 0.1 * true, (key, est)
    # With the right weights the weighted residuals are the noise itself: s^2 near 1. Its sampling spread is
    # sqrt(2 / dof) = 4 % for 800 rows; the noise estimate of the second differences adds a few %: 20 %.
    assert result["residual_variance"] == pytest.approx(1.0, rel=0.2)
    assert result["matches"][0]["noise_scale_from"] == "estimated"
    fitted = tomllib.loads((out / "rated_step_fitted.toml").read_text())
    assert {"from": "controller.tau_R", "to": "plant.tau_R"} in fitted["connections"]  # the scenario's own wiring
    assert fitted["instances"]["plant"]["parameters"]["adjMotor.J"] == result["estimates"]["plant.adjMotor.J"]["value"]


# ------------------------------------------------------------------------------------- bad recordings


@pytest.mark.parametrize("text, where, message", [
    ("t,lag.y\n0,1\n0.005,2\n", "column 1", "the first column must be 'time'"),
    ("time,y_meas\n0,1\n0,2\n", "row 3, column 1 ('time')", "times must increase strictly"),
    ("time,y_meas\n0,1\n0.005,abc\n", "row 3, column 2 ('y_meas')", "expected a finite number, got 'abc'"),
    ("time,y_meas\n0,1\n0.005\n", "row 3", "expected 2 values, got 1"),
    ("time [ms],y_meas\n0,1\n5,2\n", "column 1 ('time')", "time must be in seconds"),
    ("time,y_meas [deg]\n0,1\n0.005,2\n", "column 'y_meas'", "unit mismatch"),
    ("time,other\n0,1\n0.005,2\n", "--match lag.y", "no column 'y_meas'"),
    ("time,y_meas\n0,1\n9,2\n", "column 'time'", "the scenario runs 0 .. 2 s"),
    ("", "row 1", "empty recording"),
])
def test_a_bad_recording_exits_2_naming_the_file_and_column(lag_fmu, tmp_path, capsys, text, where, message):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    rec = tmp_path / "bad.csv"
    rec.write_text(text)
    code = main(["fit", str(sc), "--data", str(rec), "--estimate", "lag.tau=0.01:10:log", "--match",
                 "lag.y=y_meas", "--noise", "y_meas=0.01", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert "bad.csv" in err and where in err and message in err, err
    assert err.count("\n") == 1


def test_bad_options_exit_2_with_one_line(lag_fmu, tmp_path, capsys):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    rec = lag_recording(tmp_path / "rec.csv")
    base = ["fit", str(sc), "--data", str(rec), "--out", str(tmp_path / "o")]
    for extra, message in [
        (["--estimate", "lag.nope=1:2", "--match", "lag.y=y_meas"], "--estimate lag.nope=1:2"),
        (["--estimate", "lag.tau=0:1:log", "--match", "lag.y=y_meas"], "a log scale needs a positive lower bound"),
        (["--estimate", "lag.tau=0.01:1", "--drive", "lag.y=y_meas"], "only Real inputs can be driven"),
        (["--estimate", "lag.tau=0.01:1", "--match", "lag.y=y_meas", "--noise", "y_meas=-1"], "SIGMA > 0"),
        (["--estimate", "lag.tau=0.01:1", "--match", "lag.y=y_meas", "--noise", "other=1"], "not a matched column"),
    ]:
        assert main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, (extra, err)


def test_noise_scale_estimates_white_noise_on_a_smooth_signal():
    """Second differences: on a slow sine with white noise of 0.01 the estimate is within its sampling
    spread (about 1.5 / sqrt(n) relative for a MAD of 20 000 samples: 1 %; 5 % allowed)."""
    t = np.linspace(0.0, 2.0, 20001)
    y = np.sin(2 * math.pi * t) + np.random.default_rng(5).normal(0.0, 0.01, t.size)
    assert noise_scale(y) == pytest.approx(0.01, rel=0.05)


def _stats(jac: np.ndarray, r: np.ndarray, params):
    from types import SimpleNamespace

    from vsj_cosim.study.fit import _statistics

    counters = SimpleNamespace(evaluations=0, jacobians=0, failed=0)
    u = np.array([p.to_unit(0.5 * (p.lo + p.hi)) for p in params])
    return _statistics(SimpleNamespace(params=params), u, r, jac, [0.0] * len(params), 0.0, "", counters, 0.0)


def test_statistics_are_linear_regressions_and_name_what_cannot_be_identified():
    """On a given Jacobian (the unit cube = the parameters' units for bounds 0..1 and 0..2: dx/du = 1 and 2), the
    covariance is s^2 (J^T J)^-1 as numpy's inverse gives it, scaled by the chain rule; two equal columns are a
    singular direction, named, with unbounded standard errors."""
    from vsj_cosim.study.tune_spec import Param

    rng = np.random.default_rng(4)
    jac = rng.normal(size=(50, 2))
    r = rng.normal(size=50)
    params = [Param("a", "x", 0.0, 1.0), Param("a", "y", 0.0, 2.0)]
    res = _stats(jac, r, params)
    cov = float(r @ r) / 48 * np.linalg.inv(jac.T @ jac)
    assert res.stderr[0] == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-12)
    assert res.stderr[1] == pytest.approx(2.0 * math.sqrt(cov[1, 1]), rel=1e-12)  # dx/du = hi - lo = 2
    assert res.correlation[0, 1] == pytest.approx(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]), rel=1e-12)
    assert res.warnings == []
    singular = _stats(np.column_stack([jac[:, 0], jac[:, 0]]), r, params)
    assert any("cannot identify" in w and "a.x" in w and "a.y" in w for w in singular.warnings), singular.warnings
    assert singular.stderr == [math.inf, math.inf]
