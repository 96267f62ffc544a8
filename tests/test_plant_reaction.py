"""The slider's spring reaction (clamp.springReaction, default true; docs/model.md section 2): the bent bar
pushes the sliding clamps with -dU/dl, so the crank receives -dU/dl dl/dtheta_R (>= 0: towards longer l,
softer K). Without it (the paper's Eq. 30) the crank feels only friction.

Oracles: the independent scipy model (plant_oracle.bar_reaction: a complex-step derivative of the spring
energy through Eq. 27, not the FMU's closed-form dU/dl dl/dtheta_R) with the bounds of test_plant_dynamics;
the closed-form reaction at the start; and the energy balance of test_plant_energy (W_param = 0)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import IDEAL_DRIVE, PlantFactory

THETA0 = math.radians(150)
LOAD = 10.0  # N.m: the reaction grows with the square of the joint torque


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def loaded_start() -> dict:
    """The joint at rest carrying LOAD: the spring pre-deflected to hold it, the joint motor balancing it."""
    return dict(theta_R_start=THETA0, phi_1_start=o.deflection_for_torque(LOAD, o.length(THETA0)), tau_L=LOAD,
                tau_M=LOAD / (o.P.N * o.P.eta))


def frictionless_run(factory: PlantFactory, reaction: bool, times: np.ndarray) -> dict[str, np.ndarray]:
    """A frictionless clamp (clamp.f = 0) and no drive torque (ideal drive, tau_R = 0)."""
    plant = factory.open()
    try:
        plant.initialize(solver__tolerance=1e-12, tau_R=0.0, clamp__f=0.0, clamp__springReaction=reaction,
                         **loaded_start(), **IDEAL_DRIVE)
        return plant.run(times)
    finally:
        plant.close()


def test_a_frictionless_loaded_crank_creeps_towards_softer_stiffness_only_with_the_reaction(factory):
    times = np.linspace(0.0, 0.05, 501)
    with_reaction, without = (frictionless_run(factory, r, times) for r in (True, False))
    # without the reaction nothing acts on the crank: it stays put, bit for bit
    assert np.all(without["theta_R"] == THETA0) and np.all(without["crank_stuck"] == 1.0)
    assert np.all(without["K"] == without["K"][0])
    # with it the crank moves towards longer l, softer K, from the first step on, and never back
    assert np.all(np.diff(with_reaction["theta_R"]) >= 0.0) and with_reaction["theta_R"][1] > THETA0
    assert with_reaction["K"][-1] < 0.99 * with_reaction["K"][0]
    # and as the oracle computes it (the bounds of test_plant_dynamics)
    p = o.with_params(f=0.0)
    y0 = o.initial_state(THETA0, loaded_start()["phi_1_start"])
    ref = o.CrankModel(p, rtol=1e-13, atol=1e-15).simulate(y0, o.Inputs(LOAD / (o.P.N * o.P.eta), LOAD, 0.0), times)
    assert np.max(np.abs(with_reaction["theta_R"] - ref.y[4])) <= 2e-11
    assert np.max(np.abs(with_reaction["w_Rm"] / o.P.N_R - ref.y[5])) <= 3e-9
    assert np.max(np.abs(with_reaction["psi"] - (ref.y[0] - ref.y[2]))) <= 2e-12


def test_the_reaction_at_the_start_is_minus_dU_dtheta(factory):
    """The crank's initial acceleration (motor at rest, nothing else acting): J_R N_R w_R' = r eta_R / N_R
    with r the oracle's -dU/dtheta_R; the initial speed slope from the first 1 us (its change over that time,
    the jerk, is below 1e-4 relative here: bound 1e-3)."""
    dt = 1e-6
    out = frictionless_run(factory, True, np.array([0.0, dt]))
    y0 = o.initial_state(THETA0, loaded_start()["phi_1_start"])
    r = o.bar_reaction(y0, o.P)
    assert r > 0.0
    expected = r * o.P.eta_R / o.P.N_R / (o.P.J_R * o.P.N_R)
    assert out["w_Rm"][1] / o.P.N_R / dt == pytest.approx(expected, rel=1e-3)


def test_stiffening_under_load_costs_crank_work(factory):
    """The same drive torque towards stiffer K (tau_R = -0.02 N.m, ideal drive, frictionless clamp, from the
    loaded rest) moves the crank less far with the reaction than without it: the bar resists the
    shortening of l, so part of the drive's work goes into the spring energy."""
    stroke = {}
    for reaction in (True, False):
        plant = factory.open()
        try:
            plant.initialize(solver__tolerance=1e-10, tau_R=-0.02, clamp__f=0.0, clamp__springReaction=reaction,
                             **loaded_start(), **IDEAL_DRIVE)
            out = plant.run(np.linspace(0.0, 0.01, 101))
        finally:
            plant.close()
        stroke[reaction] = out["theta_R"] - THETA0
    assert np.all(stroke[True][1:] < 0.0) and np.all(stroke[False][1:] < stroke[True][1:])
