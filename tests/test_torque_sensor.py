"""The stiffness-scale estimate of mode stiffnessEst with a real torque sensor (issue 23 item 3; docs/controller.md
7.2): the weighted least-squares line tau_J = c T_model + o through the psi encoder's edge events against a
separate numpy solve of the same equations and against the truth within the bound its noise and window give; the
warning for a torque input that never changes; the closed loop of the rated scenarios with a sensor offset and
sensor noise between plant.tau_J and controller.tau_J (torque_sensor_loop.py, until the plant has its sensor)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import plant_oracle as o
import torque_sensor_loop as loop
from controller_config import ideal_controller, on_top
from fmu_helpers import Slave

TS = 1e-3
DEG = o.DEG
EST = 4  # ControlMode stiffnessEst
THETA = 135 * DEG


def open_loop(controller_dir: str, tau_of, psi_of, n: int, **params) -> tuple[Slave, dict[str, np.ndarray]]:
    """The controller alone, h = Ts, exact inputs (the paper's idealised sensors), `params` on top; records
    K_scale, est_offset, est_events after each step. The caller closes the slave (its messages stay)."""
    ctl = Slave(controller_dir, "controller")
    ctl.fmu.setDebugLogging(True, ["logStatusWarning"])
    ctl.initialize(0.0, **on_top(ideal_controller(), dict(mode=EST, K_ref=1500.0, **params)))
    rec: dict[str, list] = {"K_scale": [], "est_offset": [], "est_events": []}
    for k in range(n):
        ctl.set(psi=psi_of(k), theta_R=THETA, tau_J=tau_of(k))
        ctl.fmu.doStep(k * TS, TS)
        for name in rec:
            rec[name].append(ctl.get(name))
    return ctl, {k: np.array(v) for k, v in rec.items()}


def psi_sine(k: int) -> float:
    """A joint whose load swings: psi 1.2 +- 0.8 mrad at 1 Hz (the torque spreads over 1.2 .. 4.8 N.m)."""
    return 1.2e-3 + 0.8e-3 * math.sin(2 * math.pi * k * TS)


# ---------------------------------------------------------------- the line through the events


def least_squares_line(T: np.ndarray, tau: np.ndarray, sigma: float, est_T: float, c_prior: float,
                       o_prior: float) -> tuple[float, float, np.ndarray]:
    """numpy's solve of docs/controller.md 7.2 for an ideal psi sensor (every sample an event of variance sigma^2),
    the events weighed by exp(-age / est.T): (c, o) and their covariance (inverse of the normal matrix)."""
    age = (len(T) - 1 - np.arange(len(T))) * TS
    w = np.exp(-age / est_T) / sigma ** 2
    A = np.array([[np.sum(w * T * T) + 1 / c_prior ** 2, np.sum(w * T)],
                  [np.sum(w * T), np.sum(w) + 1 / o_prior ** 2]])
    b = np.array([np.sum(w * T * tau) + 1 / c_prior ** 2, np.sum(w * tau)])
    c, off = np.linalg.solve(A, b)
    return float(c), float(off), np.linalg.inv(A)


@pytest.mark.parametrize("c_true, offset", [(1 / 1.0614, 0.05), (1.0625, -0.05)])
def test_scale_and_offset_are_the_least_squares_line_and_converge(controller_dir: str, c_true: float,
                                                                  offset: float) -> None:
    """Ideal psi sensor (every sample an event), tau_J = c_true T(l, psi) + offset + N(0, 0.05^2) seeded: the FMU's
    (c, o) equal a separate numpy solve of the same normal equations (1e-9), and lie within 4 standard deviations
    of the truth, the standard deviations following from the noise and the window (the covariance of the line)."""
    sigma, n, est_T = 0.05, 2000, 5.0
    rng = np.random.default_rng(20)
    noise = sigma * rng.standard_normal(n)
    l = o.length(THETA)
    T = np.array([o.spring_torque(l, psi_sine(k)) for k in range(n)])
    tau = c_true * T + offset + noise
    ctl, r = open_loop(controller_dir, lambda k: tau[k], psi_sine, n, psiSensor__counts=0, est__sigma=sigma,
                       est__T=est_T, est__cPrior=0.1, est__offsetPrior=0.1)
    ctl.close()
    assert r["est_events"][-1] == n
    c, off, cov = least_squares_line(T, tau, sigma, est_T, 0.1, 0.1)
    assert r["est_offset"][-1] == pytest.approx(off, rel=1e-9, abs=1e-12)
    c_before_last, _, _ = least_squares_line(T[:-1], tau[:-1], sigma, est_T, 0.1, 0.1)
    assert r["K_scale"][-1] == pytest.approx(c_before_last, rel=1e-9)  # K_scale: the scale the sample used
    # 2000 events of 0.05 N.m over a 1.6 N.m torque spread: c to ~0.05 %, o to ~3 mN (4 sigma: a false alarm
    # once in 16000 runs; the priors' pull, 1 / (0.1^2 var), is far below that)
    assert abs(off - offset) < 4 * math.sqrt(cov[1, 1]) < 0.015, (off, math.sqrt(cov[1, 1]))
    assert abs(c - c_true) < 4 * math.sqrt(cov[0, 0]) < 0.005, (c, math.sqrt(cov[0, 0]))
    # the ratio through the origin, what the estimate was before, is off by about offset / mean torque
    ratio = float(np.sum(tau) / np.sum(T))
    assert abs(ratio / c_true - 1) > 0.5 * abs(offset) / np.mean(c_true * T)


def test_the_quantized_sensor_also_finds_the_offset(controller_dir: str) -> None:
    """The 14-bit psi encoder: only edge crossings count (about 2 per 0.38 mrad count and swing), yet the line
    through them recovers scale and offset of a noise-free sensor to the accuracy of the crossing (the torque
    changes by at most 8 mN over a sample here: within 1 % of c, 0.02 N.m of o, more than 10x below the
    0.05 N.m offset's bias of a ratio, 1.6 %)."""
    c_true, offset = 1 / 1.0614, 0.05
    l = o.length(THETA)
    ctl, r = open_loop(controller_dir, lambda k: c_true * o.spring_torque(l, psi_sine(k)) + offset, psi_sine, 2000,
                       psiSensor__counts=16384)
    ctl.close()
    assert r["est_events"][-1] >= 16  # 4 counts crossed up and down twice
    assert abs(r["K_scale"][-1] / c_true - 1) < 0.01 and abs(r["est_offset"][-1] - offset) < 0.02, r["est_offset"][-1]


# ---------------------------------------------------------------- a torque input that never changes


def test_a_torque_input_that_never_changes_while_the_joint_moves_is_reported_once(controller_dir: str) -> None:
    """tau_J fixed at 2 N.m (the right sign, so not the wrong-sign warning) while psi swings: one warning, at the
    first sample est.stuckT after the value was taken (default 0.1 s), naming the input."""
    ctl, _ = open_loop(controller_dir, lambda k: 2.0, psi_sine, 500, psiSensor__counts=16384)
    stuck = [m.message for m in ctl.messages if "has stayed exactly" in m.message]
    ctl.close()
    assert len(stuck) == 1 and stuck[0].startswith("t = 0.1 s") and "tau_J" in stuck[0] and "est.stuckT" in stuck[0]


@pytest.mark.parametrize("case", ["joint at rest", "noisy sensor"])
def test_a_constant_torque_at_rest_or_a_noisy_one_is_not_reported(controller_dir: str, case: str) -> None:
    rng = np.random.default_rng(3)
    noise = 0.05 * rng.standard_normal(500)
    if case == "joint at rest":  # the torque of a joint at rest is constant: nothing wrong with the sensor
        ctl, _ = open_loop(controller_dir, lambda k: 2.0, lambda k: 1.3e-3, 500, psiSensor__counts=16384)
    else:
        l = o.length(THETA)
        ctl, _ = open_loop(controller_dir, lambda k: o.spring_torque(l, psi_sine(k)) + noise[k], psi_sine, 500,
                           psiSensor__counts=16384)
    messages = [m.message for m in ctl.messages if "tau_J" in m.message]
    ctl.close()
    assert messages == []


# ---------------------------------------------------------------- the closed loop of the rated scenarios


@pytest.fixture(scope="module")
def dirs(controller_dir: str, plant_dir: str, signal_dir: str) -> dict[str, str]:
    return {"VSJStiffnessController": controller_dir, "VSJPlant": plant_dir, "VSJSignal": signal_dir}


def test_the_sensor_loop_is_the_masters_run(dirs, tmp_path) -> None:
    """Offset = noise = 0: the harness gives the master's run of rated_sine_best_nominal with plant.tau_J wired to
    controller.tau_J, bit for bit (so its figures are the scenario's)."""
    import tomllib

    import tomli_w
    from vsj_cosim.master.run import run_scenario
    from vsj_cosim.system.scenario import load_scenario
    data = tomllib.loads((loop.SCEN / "rated_sine_best_nominal.toml").read_text())
    data["connections"].append({"from": "plant.tau_J", "to": "controller.tau_J"})
    f = tmp_path / "est.toml"
    f.write_text(tomli_w.dumps(data))
    master = run_scenario(load_scenario(f, ['controller.mode="stiffnessEst"']), log=lambda _m: None)
    mine = loop.run(dirs, "rated_sine_best_nominal")
    assert np.array_equal(mine.K, master.values["plant.K"]) and np.array_equal(mine.K_ref, master.values["kref.y"])


@pytest.mark.parametrize("scenario", ["rated_sine_best_nominal", "rated_random_best_nominal"])
def test_tracking_with_a_sensor_offset(dirs, scenario: str) -> None:
    """Controller model E +2 %, d_T +1 % and a 0.05 N.m sensor offset, no noise. The ratio tau_J / T_model
    (est.offsetPrior = 0, the estimate before issue 23) is biased by o / m = 0.05 / 3.1 N.m = 1.6 % (m: the events'
    mean torque on these references), which shows in the tracking (above 1.2 %); the line's intercept takes the
    offset out, to within the crossings' error (no sensor noise): the error stays below issue 23's 1 % and below
    half the ratio's."""
    model = loop.MISMATCH["E+2/dT+1"]
    ratio = loop.run(dirs, scenario, {**model, "est.offsetPrior": 0.0}, offset=0.05).tracking()["mean"]
    line = loop.run(dirs, scenario, model, offset=0.05)
    assert ratio > 0.012 and line.tracking()["mean"] < min(0.01, 0.5 * ratio), (ratio, line.tracking())
    assert abs(line.tau_offset[-1] - 0.05) < 0.02  # the intercept found (to the accuracy of ~100 edge events)


# the scale's noise after the ~100 edge events of a 2 s run: sigma_e sqrt(1 + m^2/s^2) / (m sqrt N) with sigma_e
# 0.05 N.m, m = 3.1 and s = 1.7 N.m (the events' torque mean and spread on these references)
SIGMA_C = 0.05 * math.sqrt(1 + (3.1 / 1.7) ** 2) / (3.1 * math.sqrt(100))
EXACT_SENSOR = 0.005  # the loop's error with an exact sensor and this model error (0.35-0.38 %, docs 7.2)


@pytest.mark.parametrize("offset", [0.0, 0.05])
@pytest.mark.parametrize("scenario", ["rated_sine_best_nominal", "rated_random_best_nominal"])
def test_tracking_with_sensor_noise(dirs, scenario: str, offset: float) -> None:
    """0.05 N.m rms white noise per sample (one seeded draw), with and without the 0.05 N.m offset, controller model
    E +2 %, d_T +1 %: the scale ends within 3 SIGMA_C (0.35 %) of the truth, and the tracking error stays below
    the exact-sensor loop's plus that (1.5 %; issue 23's 1 % holds for the mean over noise draws, docs 7.2)."""
    r = loop.run(dirs, scenario, loop.MISMATCH["E+2/dT+1"], offset=offset, noise=0.05, seed=1)
    c_true = 1 / (1.02 * 1.01 ** 4)
    assert abs(r.K_scale[-1] / c_true - 1) < 3 * SIGMA_C, r.K_scale[-1]
    assert r.tracking()["mean"] < EXACT_SENSOR + 3 * SIGMA_C, r.tracking()
