"""VSJPlant dynamics against the independent scipy oracle (tests/plant_oracle.py, DOP853 at
rtol 1e-12), with the FMU's embedded integrator at solver.tolerance = 1e-10.

Every signal is held to tolerances.bound of the two tolerances, the signal's scale and (for the crank's
stick-slip and stop events) the 1e-12 s event location; the ringing frequency from zero crossings to
1e-4 relative of the linearization (a 2001-sample record resolves a period to 1e-5). The oracle's own
error (DOP853 vs Radau at rtol 1e-12) is 3e-11 rad/s in w_2, inside its share of the bound.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import IDEAL_DRIVE, PlantFactory
from tolerances import FMU_EVENT_TOL, assert_within

TOL = 1e-10
TOLS = (TOL, 1e-12)  # the FMU's, the oracle's (CrankModel's default rtol)
T_OPEN = np.linspace(0.0, 2.0, 4001)
OPEN_LOOP_K = [368.0, 1000.0, 2000.0, "max"]


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def crank_angle_for(K: float | str) -> float:
    return o.P.theta_min if K == "max" else o.angle_for_stiffness(K)


def run_open_loop(factory: PlantFactory, theta: float, times: np.ndarray, **extra: float) -> dict:
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=theta, solver__tolerance=TOL, tau_M=0.64, tau_L=2.0, **extra)
        return plant.run(times)
    finally:
        plant.close()


@pytest.mark.parametrize("K", OPEN_LOOP_K)
def test_open_loop_matches_oracle(factory, K):
    """Figs. 14-16 setup (tau_M = 0.64, tau_L = 2, crank held). K = 3968 is not reachable within the
    crank stops (it needs l = 9.6 mm < l(120 deg) = 9.68 mm): 'max' is 3901.1 at 120 deg."""
    theta = crank_angle_for(K)
    fmu = run_open_loop(factory, theta, T_OPEN)
    ref = o.CrankModel().simulate(o.initial_state(theta), o.Inputs(0.64, 2.0, 0.0), T_OPEN)
    assert np.array_equal(ref.t, T_OPEN) and not ref.events
    if K != "max":
        assert fmu["K"][0] == pytest.approx(K, rel=1e-9)
    assert np.all(fmu["theta_R"] == theta) and np.all(fmu["crank_stuck"] == 1.0)
    assert_within("w_1", fmu["w_1"], ref.y[1], TOLS, nominal=1.0)
    assert_within("w_2", fmu["w_2"], ref.y[3], TOLS, nominal=1.0)
    assert_within("psi", fmu["psi"], ref.y[0] - ref.y[2], TOLS, nominal=1e-3)
    assert_within("phi_2", fmu["phi_2"], ref.y[2], TOLS, nominal=1.0)
    assert_within("phi_1", fmu["phi_1"], ref.y[0], TOLS, nominal=1.0)
    # Final speed 1.586 rad/s for every K: the ringing (decay rate 2.4/s) is averaged out over the
    # last 0.5 s; what remains is far below the 5e-4 of the printed value's last digit.
    last = T_OPEN >= 1.5
    assert abs(np.mean(fmu["w_2"][last]) - 1.586) <= 1e-3
    assert abs(np.mean(fmu["w_1"][last]) - 1.586) <= 1e-3
    assert abs(o.steady_output_speed(0.64, 2.0) - 1.586) <= 5e-4


def ringing_frequency(t: np.ndarray, w: np.ndarray, mean: float) -> float:
    """Angular frequency from the zero crossings of w - mean (linear interpolation)."""
    s = w - mean
    k = np.nonzero(np.sign(s[:-1]) != np.sign(s[1:]))[0]
    tz = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    return math.pi * (len(tz) - 1) / (tz[-1] - tz[0])


@pytest.mark.parametrize("K, paper_w", [(368.0, 76.0), (3968.2, 249.0)])
def test_lightly_damped_mode(factory, K, paper_w):
    """MODEL_NOTES: ~76 rad/s at K = 368 and ~249 rad/s at K = 3968, damping ratio 0.01-0.03. The
    oracle's linearization must give them; the FMU's ringing (zero crossings of w_2 - steady speed
    after the slow mode at -21.6/s has died out) must match the linearization's damped frequency.
    K = 3968 requires l = 9.6 mm, i.e. theta_R = 119.7 deg: the lower crank stop is moved to 119 deg
    for this case only (outside the paper's interference-free range)."""
    modes = o.joint_modes(K)
    osc = modes[np.argmax(modes.imag)]
    assert abs(abs(osc) - paper_w) <= 0.5
    assert 0.009 <= -osc.real / abs(osc) <= 0.035  # 0.0099 at K = 3968: 'about 0.01'
    theta = o.angle_for_stiffness(K)
    times = np.arange(0.0, 2.0 + 5e-5, 1e-4)
    fmu = run_open_loop(factory, theta, times, crank__theta_R_min=math.radians(119.0))
    window = times >= 0.6
    w_fmu = ringing_frequency(times[window], fmu["w_2"][window], o.steady_output_speed(0.64, 2.0))
    assert w_fmu == pytest.approx(osc.imag, rel=1e-4)


# ---------------------------------------------------------------- the crank

# The crank cases below are set up on Eq. 29's friction lever L3 (clamp.lever = 1; the kinematic default is
# covered by test_plant_friction.py): with the default |dl/dtheta_R|, 19 mm at 150 deg, the backward
# breakaway at 20 N.m exceeds the electrical drive's 0.2 N.m.
P_L3 = replace(o.P, lever="L3")


def static_start(theta: float, torque: float = 20.0) -> dict[str, float]:
    """Start values of an exact static equilibrium at joint torque `torque`, crank at theta."""
    psi = o.deflection_for_torque(torque, o.length(theta))
    return {"theta_R_start": theta, "phi_1_start": psi, "tau_M": torque / (50 * 0.8), "tau_L": torque}


def breakaway_torque(theta: float, torque: float = 20.0, direction: int = 1) -> float:
    """|tau_R| that starts the crank in `direction` from rest at joint torque `torque`: the clamp friction
    at the motor less (forward) or plus (backward) the bar's reaction there (clamp.springReaction, default)."""
    y = o.initial_state(theta, o.deflection_for_torque(torque, o.length(theta)))
    friction = o.crank_friction_at_motor(y, P_L3, moving=False)
    return friction - direction * o.reaction_at_motor(y, direction, P_L3)


def run_crank_case(factory: PlantFactory, theta: float, tau_R: float, times: np.ndarray):
    start = static_start(theta)
    plant = factory.open()
    try:
        plant.initialize(solver__tolerance=TOL, tau_R=tau_R, clamp__lever=1, **start, **IDEAL_DRIVE)
        fmu = plant.run(times)
        n_events = plant.get("solver.nEvents")
    finally:
        plant.close()
    y0 = o.initial_state(theta, start["phi_1_start"])
    ref = o.CrankModel(P_L3).simulate(y0, o.Inputs(start["tau_M"], start["tau_L"], tau_R), times)
    return fmu, ref, n_events


@pytest.mark.parametrize("factor, expect", [(1.02, "stick-slip"), (1.1, "stick-slip"), (2.0, "upper stop"),
                                            (-1.02, "lower stop"), (-1.5, "lower stop")])
def test_crank_under_load_matches_oracle(factory, factor, expect):
    """Crank under 20 N.m joint torque, tau_R a constant `factor` times the breakaway torque: slides,
    sticks again when the clamp friction grows (stick-slip), or runs into an end stop."""
    theta = math.radians(150)
    tau_R = factor * breakaway_torque(theta, direction=1 if factor > 0 else -1)
    times = np.linspace(0.0, 0.3, 3001)
    fmu, ref, n_events = run_crank_case(factory, theta, tau_R, times)
    kinds = {name for _, name in ref.events}
    if expect == "stick-slip":
        assert "rest" in kinds and "stop" not in kinds
    else:
        assert kinds == {"stop"}
        assert fmu["theta_R_stop"][-1] == (1.0 if expect == "upper stop" else -1.0)
        assert fmu["theta_R"][-1] == pytest.approx(o.P.theta_max if factor > 0 else o.P.theta_min, abs=1e-15)
    assert n_events == len(ref.events)
    ev = dict(t=ref.t, event_tol=FMU_EVENT_TOL)
    assert_within("theta_R", fmu["theta_R"], ref.y[4], TOLS, nominal=0.1, **ev)
    assert_within("w_R", fmu["w_R"], ref.y[5], TOLS, nominal=1.0, **ev)
    assert_within("w_2", fmu["w_2"], ref.y[3], TOLS, nominal=1.0, **ev)
    assert_within("psi", fmu["psi"], ref.y[0] - ref.y[2], TOLS, nominal=1e-3, **ev)
    assert np.all(fmu["theta_R"] >= o.P.theta_min - 1e-15) and np.all(fmu["theta_R"] <= o.P.theta_max + 1e-15)
    # Held intervals (stuck in both) are exactly constant in the FMU.
    stuck = fmu["crank_stuck"] == 1.0
    assert np.all(fmu["w_R"][stuck] == 0.0)


@pytest.mark.parametrize("factor", [0.0, 0.5, 0.99, -0.99])
def test_stiction_holds_exactly(factory, factor):
    """tau_R below breakaway (or zero) with the crank at rest under a static 20 N.m: theta_R does
    not move at all, bit for bit. 1.01 x breakaway, in contrast, moves it (the test can fail)."""
    theta = math.radians(150)
    for f in (factor, math.copysign(1.01, factor)):
        plant = factory.open()
        try:
            plant.initialize(solver__tolerance=1e-6, tau_R=f * breakaway_torque(theta, direction=1 if f >= 0 else -1),
                             clamp__lever=1, **static_start(theta))
            out = plant.run(np.linspace(0.0, 0.5, 501))
        finally:
            plant.close()
        held = np.all(out["theta_R"] == theta) and np.all(out["w_R"] == 0.0) and np.all(out["crank_stuck"] == 1.0)
        assert held == (abs(f) < 1.0)


def test_coasting_crank_comes_to_rest_and_stays(factory):
    """Crank launched at w_R = 2 rad/s under 20 N.m with tau_R = 0: the clamp friction stops it in
    finite time (the oracle's 'rest' event) and from then on theta_R is constant bit for bit."""
    theta = math.radians(150)
    start = static_start(theta)
    times = np.linspace(0.0, 0.02, 2001)
    plant = factory.open()
    try:
        plant.initialize(solver__tolerance=TOL, w_R_start=2.0, **start, **IDEAL_DRIVE)
        fmu = plant.run(times)
    finally:
        plant.close()
    y0 = o.initial_state(theta, start["phi_1_start"])
    y0[5] = 2.0
    ref = o.CrankModel().simulate(y0, o.Inputs(start["tau_M"], start["tau_L"], 0.0), times)
    assert [name for _, name in ref.events] == ["rest"]
    t_rest = ref.events[0][0]
    after = times > t_rest + 1e-5
    assert fmu["crank_stuck"][0] == 0.0 and np.all(fmu["crank_stuck"][after] == 1.0)
    assert np.all(fmu["theta_R"][after] == fmu["theta_R"][after][0])
    assert_within("theta_R", fmu["theta_R"], ref.y[4], TOLS, nominal=0.1, t=ref.t, event_tol=FMU_EVENT_TOL)
    assert fmu["theta_R"][-1] - theta > 1e-4


def test_crank_at_rest_without_drive_stays_put(factory):
    """tau_R = 0 and the crank at rest: it stays put exactly, unloaded and under a ringing load."""
    for start in ({"theta_R_start": math.radians(135)},
                  {"theta_R_start": math.radians(170), "tau_M": 0.64, "tau_L": 2.0}):
        plant = factory.open()
        try:
            plant.initialize(**start)
            out = plant.run(np.linspace(0.0, 1.0, 501))
        finally:
            plant.close()
        assert np.all(out["theta_R"] == start["theta_R_start"]) and np.all(out["w_R"] == 0.0)


def test_crank_breaks_away_from_the_stop_only_inward(factory):
    """Resting on the upper stop: pushing further holds it; pulling beyond breakaway moves it off."""
    theta = o.P.theta_max
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=theta, tau_R=0.2)
        out = plant.run(np.linspace(0.0, 0.1, 101))
        assert np.all(out["theta_R"] == plant.get("crank.theta_R_max")) and np.all(out["theta_R_stop"] == 1.0)
        plant.set(tau_R=-0.01)
        out = plant.run(np.linspace(0.1, 0.2, 101))
        assert out["theta_R"][-1] < theta - 0.01 and out["theta_R_stop"][-1] == 0.0
    finally:
        plant.close()


def test_deflection_stop_limits_psi(factory):
    """A load beyond what the spring bar can hold at 8 deg (K_min sin 8 deg = 49 N.m) drives psi
    into the elastic stop: contact, bounce off (release), contact again. psi stays within 8 deg plus
    the contact compliance, contact is reported, and the run agrees with the oracle's own stop model within
    tolerances.bound (the push law's kink max(0, ...) is located by neither integrator, but their step
    control holds each step's error to the tolerance through it)."""
    times = np.linspace(0.0, 0.5, 2001)
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=o.P.theta_max, tau_M=0.3, tau_L=80.0, solver__tolerance=TOL)
        out = plant.run(times)
        n_events = plant.get("solver.nEvents")
    finally:
        plant.close()
    ref = o.CrankModel().simulate(o.initial_state(o.P.theta_max), o.Inputs(0.3, 80.0, 0.0), times)
    assert [name for _, name in ref.events] == ["contact +", "release", "contact +"] and n_events == 3
    assert_within("psi", out["psi"], ref.y[0] - ref.y[2], TOLS, nominal=1e-3)
    assert_within("w_2", out["w_2"], ref.y[3], TOLS, nominal=1.0)
    assert_within("w_1", out["w_1"], ref.y[1], TOLS, nominal=1.0)
    # Settled: the stop carries the excess over the bar's 49 N.m, at most 80 N.m / stop.c (1e5).
    assert o.P.psi_max < out["psi"][-1] <= o.P.psi_max + 80.0 / 1e5
    # A stop worth the name: the impact overshoot of the elastic stop (c = 1e5, d = 100; the oracle's own
    # value, which the FMU matches above) stays under 0.5 deg, a requirement on the stop, not a measurement.
    assert np.max(out["psi"]) <= o.P.psi_max + math.radians(0.5)
    assert np.any(out["psi_stop"] == 1.0) and np.all(out["psi_stop"][out["psi"] < o.P.psi_max - 1e-9] == 0.0)
    contact = out["psi_stop"] == 1.0
    assert np.all(out["tau_stop"][contact] >= 0.0) and np.all(out["tau_stop"][~contact] == 0.0)
    assert np.all(out["psi_stop"] >= 0.0)
