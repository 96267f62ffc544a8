"""Friction options of the adjustment train (docs/model.md, section 2; defaults = the paper's Eq. 29):
the clamp friction's lever |dl/dtheta_R| from the kinematics instead of L3 (clamp.lever), static
friction above kinetic with a Stribeck decay (clamp.staticRatio, clamp.w_stribeck), and the
gearbox no-load Coulomb torque at the motor (adjGear.tau_noLoad).

Against the independent oracle (Radau at rtol 1e-11, as the rated drive is stiff:
plant_oracle.stiff_safe_method; the FMU at solver.tolerance 1e-12): every signal within
tolerances.bound of the two tolerances, the signal's scale and the 1e-12 s event location; the
stiction thresholds of each option hold bit for bit, and the energy balance closes within
test_plant_energy.energy_bound."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import PlantFactory, joined, run_segments
from tolerances import FMU_EVENT_TOL, assert_within

THETA0 = math.radians(150)
FMU_TOL, ORACLE_RTOL = 1e-12, 1e-11
PSI20 = o.deflection_for_torque(20.0, o.length(THETA0))
# The options are changes from the paper's Eq. 29 friction (lever L3, clamp.lever = 1), the base of this module:
# on the default lever |dl/dtheta_R| (19 mm at 150 deg) the static 1.5 x case at 20 N.m exceeds the drive's 0.2 N.m.
BASE = replace(o.P, lever="L3")
BASE_FMU = {"clamp__lever": 1}
OPTIONS = {
    # name: (FMU parameters, oracle parameters)
    "kinematic lever": ({"clamp__lever": 2}, {"lever": "kinematic"}),
    "static 1.5 x kinetic": ({"clamp__staticRatio": 1.5}, {"static_ratio": 1.5}),
    "gearbox no-load torque": ({"adjGear__tau_noLoad": 0.005}, {"tau_gear0": 0.005}),
}


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def breakaway(p: o.Params, torque: float = 20.0, theta: float = THETA0, direction: int = 1) -> float:
    """Static friction at the motor against starting, at a static joint torque (oracle formulas)."""
    y = o.initial_state(theta, o.deflection_for_torque(torque, o.length(theta)))
    # the static friction less (forward) or plus (backward) the bar's reaction at the motor
    return p.tau_gear0 + o.crank_friction_at_motor(y, p, moving=False) - direction * o.reaction_at_motor(y, direction, p)


def start(load: str) -> dict:
    if load == "20 N.m":
        return dict(theta_R_start=THETA0, phi_1_start=PSI20, tau_M=0.5, tau_L=20.0)
    return dict(theta_R_start=THETA0, tau_M=0.64, tau_L=2.0)


def schedule(load: str, p: o.Params) -> list[tuple[float, float]]:
    if load == "20 N.m":  # stick-slip: just above the breakaway torque, both ways
        b, b_back = breakaway(p), breakaway(p, direction=-1)
        return [(1.05 * b, 0.1), (-1.05 * b_back, 0.1), (1.02 * b, 0.1)]
    return [(0.03, 0.05), (-0.03, 0.08), (0.025, 0.05), (-0.01, 0.05)]


@pytest.mark.slow
@pytest.mark.parametrize("load", ["20 N.m", "2 N.m"])
@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_friction_option_matches_oracle(factory, option, load):
    fmu_params, oracle_params = OPTIONS[option]
    p = replace(BASE, drive="rated", **oracle_params)
    st, sched = start(load), schedule(load, p)
    plant = factory.open()
    try:
        plant.initialize(solver__tolerance=FMU_TOL, tau_R=sched[0][0], adjMotor__drive=2, **st,
                         **(BASE_FMU | fmu_params))
        segments = run_segments(plant, sched, 1e-4)
    finally:
        plant.close()
    fmu = joined(segments)
    y0 = o.initial_state(st["theta_R_start"], st.get("phi_1_start", 0.0))
    ref = o.CrankModel(p, rtol=ORACLE_RTOL, atol=ORACLE_RTOL * 1e-2).simulate_segments(
        y0, [(o.Inputs(st["tau_M"], st["tau_L"], s["tau_R"][0]), s["t"]) for s in segments])
    kinds = [name for _, name in ref.events]
    assert "rest" in kinds and np.any(fmu["crank_stuck"] == 1.0) and np.any(fmu["crank_stuck"] == 0.0)
    tols, ev = (FMU_TOL, ORACLE_RTOL), dict(t=ref.t, event_tol=FMU_EVENT_TOL)
    assert_within("theta_R", fmu["theta_R"], ref.y[4], tols, nominal=0.1, **ev)
    assert_within("w_R", fmu["w_Rm"] / o.P.N_R, ref.y[5], tols, nominal=1.0, **ev)
    assert_within("w_2", fmu["w_2"], ref.y[3], tols, nominal=1.0, **ev)
    assert_within("psi", fmu["psi"], ref.y[0] - ref.y[2], tols, nominal=1e-3, **ev)
    # the option matters: the paper's friction gives a visibly different crank path
    plain = o.CrankModel(replace(BASE, drive="rated"), rtol=1e-10, atol=1e-12).simulate_segments(
        y0, [(o.Inputs(st["tau_M"], st["tau_L"], s["tau_R"][0]), s["t"]) for s in segments])
    assert np.max(np.abs(plain.y[4] - ref.y[4])) > 1e-4


@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_stiction_threshold_of_each_option(factory, option):
    """Crank at rest under a static 20 N.m: 0.99 x the option's breakaway torque holds it bit for bit,
    1.01 x moves it. For the static/kinetic pair, 1.4 x the kinetic threshold (below static) holds."""
    fmu_params, oracle_params = OPTIONS[option]
    p = replace(BASE, **oracle_params)
    factors = [0.99, 1.01, -0.99, -1.01]
    if option.startswith("static"):
        friction_only = replace(p, spring_reaction=False)
        assert breakaway(friction_only) == pytest.approx(1.5 * breakaway(replace(BASE, spring_reaction=False)), rel=1e-12)
        factors += [1.4 / 1.5]
    for factor in factors:
        plant = factory.open()
        try:
            b = breakaway(p, direction=1 if factor > 0 else -1)
            # the ideal drive: the backward threshold (0.203 N.m with the reaction) exceeds the motor's 0.2 N.m
            plant.initialize(solver__tolerance=1e-8, tau_R=factor * b, adjMotor__drive=1, **start("20 N.m"),
                             **(BASE_FMU | fmu_params))
            out = plant.run(np.linspace(0.0, 0.2, 201))
        finally:
            plant.close()
        held = np.all(out["theta_R"] == THETA0) and np.all(out["w_Rm"] == 0.0)
        assert held == (abs(factor) < 1.0), factor
        if option == "kinematic lever":
            lever = abs(o.length_slope(THETA0))
            assert out["tau_f"][0] == pytest.approx(0.1 * out["F_B"][0] * lever, rel=1e-12)


def test_sliding_below_static_friction_neither_chatters_nor_creeps(factory):
    """Static 1.5 x kinetic at 20 N.m, launched at 0.5 rad/s towards the lower stop (where the clamp
    friction falls with l) with a drive of 1.2 x the kinetic friction (above kinetic, below static):
    it keeps sliding without a single stick event until the stop. Launched upwards with 0.8 x it comes
    to rest once and then stays exactly put: no chatter, no creep. The bar's reaction is off (the
    premise is the friction alone; the reaction's own tests are test_plant_reaction.py)."""
    fmu_params, oracle_params = OPTIONS["static 1.5 x kinetic"]
    kinetic = breakaway(replace(BASE, spring_reaction=False))
    for factor, rests in ((-1.2, 0), (0.8, 1)):
        plant = factory.open(logging_on=True)
        try:
            plant.fmu.setDebugLogging(True, ["logEvents"])
            plant.initialize(solver__tolerance=1e-8, tau_R=factor * kinetic, w_R_start=math.copysign(0.5, factor),
                             adjMotor__drive=1, clamp__springReaction=False,
                             **start("20 N.m"), **(BASE_FMU | fmu_params))
            out = plant.run(np.linspace(0.0, 0.3, 301))
        finally:
            plant.close()
        sticks = [m for m in plant.messages if "sticks" in m.message]
        assert len(sticks) == rests
        if rests:
            after = out["crank_stuck"] == 1.0
            assert np.all(out["theta_R"][after] == out["theta_R"][after][0])
        else:
            assert np.all(out["crank_stuck"][out["theta_R_stop"] == 0.0] == 0.0)
            assert out["theta_R_stop"][-1] == -1.0


@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_energy_balance_with_friction_option(factory, option):
    """test_plant_energy's run (ideal drive, W_R from the motor angle) with each option: the balance
    closes within the same energy_bound."""
    import test_plant_energy as energy

    residual, out = energy.balance(energy.run(factory, **OPTIONS[option][0]))
    assert np.any(out["crank_stuck"] == 1.0) and np.ptp(out["theta_R"]) > math.radians(20)
    assert np.max(np.abs(residual)) <= energy.energy_bound(out, 1e-10)
