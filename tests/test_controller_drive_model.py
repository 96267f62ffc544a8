"""VSJStiffnessController's model of the drive as built (issue 23; docs/controller.md 7.1): the current-loop
compensation against a numerical solution of the lag it compensates, and the friction lever and spring
reaction of the feed-forward against the independent static model (plant_oracle: complex-step derivatives of
the spring energy through Eq. 27, not the FMU's closed forms)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import plant_oracle as o
from controller_config import ideal_controller, on_top
from fmu_helpers import Slave
from test_controller_modes import MODES, sine_inputs

TS = 1e-3
TAU_MAX = 0.2  # the controller's tauMax (its default, the rated 0.2 N.m)


def torques(controller_dir: str, n: int, **params) -> dict[str, np.ndarray]:
    """Open loop, h = Ts, the inputs of test_controller_modes.sine_inputs; tau_R and tau_ff after each step."""
    ctl = Slave(controller_dir, "controller")
    ctl.initialize(0.0, **on_top(ideal_controller(), params))
    out: dict[str, list[float]] = {"tau_R": [], "tau_ff": [], "w_ref": []}
    for k in range(n):
        ctl.set(**sine_inputs(k))
        ctl.fmu.doStep(k * TS, TS)
        for name, value in zip(out, ctl.reals(*out)):
            out[name].append(value)
    ctl.close()
    return {k: np.array(v) for k, v in out.items()}


def lag_means(u: np.ndarray, f_c: float) -> np.ndarray:
    """Mean over each sample of the torque a first-order lag tau' = (u - tau) 2 pi f_c delivers behind the
    zero-order-held command u, starting settled on u[0]: an adaptive Runge-Kutta solve with the integral of
    tau as a second state (rtol 1e-11), one sample at a time so that no step straddles a jump of u."""
    wc = 2 * math.pi * f_c
    tau, means = float(u[0]), []
    for uk in u:
        sol = solve_ivp(lambda _t, y, uk=uk: [wc * (uk - y[0]), y[0]], (0.0, TS), [tau, 0.0], method="DOP853",
                        rtol=1e-11, atol=1e-14)
        tau = float(sol.y[0, -1])
        means.append(sol.y[1, -1] / TS)
    return np.array(means)


@pytest.mark.parametrize("delay", [0, 1])
def test_current_loop_compensation_delivers_the_computed_torque_on_average(controller_dir: str, delay: int) -> None:
    # The stiffness loop with its PID running: in open loop the computation does not depend on the output, so
    # the run without compensation gives the torques the controller wants, and the compensated command, through
    # the lag, must deliver each of them as its mean over the sample.
    n, f_c = 400, 1000.0
    common = dict(mode=MODES["stiffnessFF"], delaySamples=delay, ff__J=6e-5, ff__B=1.5e-3, ff__f=0.1, ff__Tf=3e-3,
                  pid__Kp=0.3, pid__Ki=1.0, pid__Kd=2e-3, pid__Tf=2e-3)  # a soft PID: torques mostly within tauMax
    want = torques(controller_dir, n, **common)["tau_R"]
    got = torques(controller_dir, n, ff__currentLoopBandwidth=f_c, **common)["tau_R"]
    free = np.abs(got) < TAU_MAX  # the compensated command is clipped at the current limit: not exact there
    assert free.mean() > 0.9
    delivered = lag_means(got, f_c)
    # Where the command is not clipped (and its predecessor was not: the model starts the sample from it), the
    # mean matches to the solver's accuracy: rtol 1e-11 on torques of at most 0.2 N.m, over 400 samples.
    exact = free & np.concatenate(([True], free[:-1]))
    assert np.max(np.abs(delivered[exact] - want[exact])) < 1e-9
    # the compensation is not the identity: without it the lag would deliver a different mean
    assert np.max(np.abs(lag_means(want, f_c) - want)) > 1e-3
    assert np.max(np.abs(got - want)) > 1e-3
    assert np.all(np.abs(got) <= TAU_MAX)


def test_compensation_off_by_default_is_bit_for_bit(controller_dir: str) -> None:
    base = torques(controller_dir, 200, mode=MODES["stiffnessFF"])
    off = torques(controller_dir, 200, mode=MODES["stiffnessFF"], ff__currentLoopBandwidth=0.0)
    assert np.array_equal(base["tau_R"], off["tau_R"])


@pytest.mark.parametrize("lever", ["eccentricity", "kinematic"])
def test_feedforward_lever_and_reaction_follow_the_static_model(controller_dir: str, lever: str) -> None:
    # The PID off: tau_ff alone. The oracle: friction with the lever L3 or |dl/dtheta_R| (complex step) and the
    # bar's reaction -dU/dtheta_R at the measured psi and crank angle, seen at the motor with the gearbox's
    # efficiency against the power flow, blended between the two directions like the friction's sign.
    n = 300
    p = dict(ff__Tf=3e-3, ff__lead=1.5e-3, ff__J=6e-5, ff__B=1.5e-3, ff__f=0.1, ff__eta=0.8, ff__wSmooth=0.05)
    r = torques(controller_dir, n, mode=MODES["stiffnessFF"], pid__Kp=0.0, pid__Ki=0.0, pid__Kd=0.0, corr__k=0.0,
                ff__reaction=True, ff__lever=1 if lever == "eccentricity" else 2, **p)
    base = torques(controller_dir, n, mode=MODES["stiffnessFF"], pid__Kp=0.0, pid__Ki=0.0, pid__Kd=0.0, corr__k=0.0,
                   **p)
    par = o.with_params(eta_R=p["ff__eta"], f=p["ff__f"], lever="L3" if lever == "eccentricity" else "kinematic",
                        spring_reaction=True)
    a = TS / (p["ff__Tf"] + TS)
    w = acc = 0.0
    th_prev = None
    reactions = []
    for k in range(n):
        u = sine_inputs(k)
        # the reference motion is the same in both runs (base checks it against its own equations elsewhere)
        th_ref = o.angle_for_length(o.length_for_stiffness(u["K_ref"], u["psi"]))
        if th_prev is not None:
            w_prev = w
            w += a * ((th_ref - th_prev) / TS - w)
            acc += a * ((w - w_prev) / TS - acc)
        th_prev = th_ref
        speed = w + p["ff__lead"] * acc
        y = o.initial_state(u["theta_R"], u["psi"])
        s = float(np.clip(speed / p["ff__wSmooth"], -1, 1))
        react = 0.5 * (1 + s) * o.reaction_at_motor(y, +1, par) + 0.5 * (1 - s) * o.reaction_at_motor(y, -1, par)
        reactions.append(react)
        tau_ff = p["ff__J"] * acc + p["ff__B"] * speed + s * o.crank_friction_at_motor(y, par) - react
        # the reference angle through brentq and the derivatives by complex step: agreement to 1e-7 relative
        assert r["tau_ff"][k] == pytest.approx(tau_ff, rel=1e-6, abs=1e-9), k
    reactions = np.array(reactions)
    # the reaction is small at these deflections (psi ~ 1 mrad: 0.1-0.3 mN.m against ~9 mN.m of friction) but
    # 1e4 times the comparison's tolerance, so a missing or mis-signed term fails above
    assert np.max(np.abs(reactions)) > 1e-4
    assert np.max(np.abs(r["tau_ff"] - base["tau_ff"])) > 1e-4


def test_the_back_emf_behind_the_current_loop_is_the_apparent_inertia_robust_best_derives() -> None:
    # bench/robust_best.py scales the gains by (J_R + J_el) / J_R with J_el = k^2 / (R 2 pi f_c) from the datasheet.
    # Oracle: the driver of plant_oracle (its own k and R from the rating, its PI) integrated with scipy while the
    # motor accelerates at a constant rate a; once the loop has settled, the torque it falls short of the command is
    # J_el a exactly (the ramp response of s / ((L s + R)(s + w_c)) at s -> 0), whatever a.
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import robust_best

    p = o.P
    assert robust_best.K_T == pytest.approx(p.k, rel=1e-12) and robust_best.R_A == pytest.approx(p.R, rel=1e-12)
    tau_cmd = 0.05
    for a in (200.0, 1000.0):  # motor-shaft accelerations, rad/s^2 (the crank's ~10-50 rad/s^2)
        def rhs(t: float, y: np.ndarray, a: float = a) -> list[float]:
            w = a * t
            state = np.zeros(9)
            state[7], state[8] = y
            err, v, _v_u = o.current_loop(state, o.Inputs(tau_R=tau_cmd), p)
            return [(v - p.R * y[0] - p.k * w) / p.L_a, 2 * math.pi * p.f_c * p.R * err]
        i0 = tau_cmd / p.k
        sol = solve_ivp(rhs, (0.0, 0.02), [i0, p.R * i0], method="Radau", rtol=1e-10, atol=1e-13)
        shortfall = tau_cmd - p.k * sol.y[0, -1]
        # after 20 ms = 126 time constants of the loop the transient is gone (exp(-126)); the solver's rtol 1e-10
        assert shortfall == pytest.approx(robust_best.J_EL * a, rel=1e-6)
    assert robust_best.SCALE == pytest.approx(1.0 + robust_best.J_EL / p.J_R, rel=1e-12)
    assert 2.0 < robust_best.SCALE < 3.0  # the motor seems 2.45 times as heavy: the reason for the scaling
