"""Gearbox backlash between the adjustment motor and the crank (adjGear.backlash, docs/model.md):
a dead band at the crank inside which the motor turns freely while the inertia-free crank is held
by the clamp friction; taking up the play is an event, and a motor that meets a crank resting on
its end stop is stopped dead.

Against the independent oracle (its own motor-angle state and engage/rest/stop/breakaway events; the
FMU at solver.tolerance 1e-13; the oracle DOP853 at rtol 1e-13 for the ideal drive, Radau at 1e-11 for
the stiff rated drive, plant_oracle.stiff_safe_method), each drive, 1 deg of backlash: every signal
within tolerances.bound of the two tolerances, the signal's scale and the 1e-12 s event location, and
the same sequence of events. Taking up the play is located to 1e-12 s; the FMU hands the located
overshoot to the crank and corrects the speed for the clamp friction over it (without that correction
the crank angle is off by 5e-11 rad, still inside the bound: test_plant_dynamics' event tests cover it)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import PlantFactory, joined, run_segments
from tolerances import FMU_EVENT_TOL, assert_within

B = math.radians(1.0)
THETA0 = math.radians(150)
PSI20 = o.deflection_for_torque(20.0, o.length(THETA0))
# Eq. 29's lever L3 in this module (clamp.lever = 1): with the default |dl/dtheta_R| (19 mm at 150 deg) the
# backward breakaway at 20 N.m, friction plus the bar's reaction, exceeds the rated drive's 0.2 N.m.
P_L3 = replace(o.P, lever="L3")
Y20 = o.initial_state(THETA0, PSI20)
BREAKAWAY = o.crank_friction_at_motor(Y20, P_L3, moving=False) - o.reaction_at_motor(Y20, 1, P_L3)
BREAKAWAY_BACK = o.crank_friction_at_motor(Y20, P_L3, moving=False) + o.reaction_at_motor(Y20, -1, P_L3)
CASES = {
    # name: (start, schedule of (tau_R, duration))
    "reversals at 2 N.m": (dict(theta_R_start=THETA0, tau_M=0.64, tau_L=2.0),
                           [(0.015, 0.05), (-0.015, 0.08), (0.013, 0.05), (-0.005, 0.05)]),
    "stick-slip at 20 N.m": (dict(theta_R_start=THETA0, phi_1_start=PSI20, tau_M=0.5, tau_L=20.0),
                             [(1.1 * BREAKAWAY, 0.1), (-1.1 * BREAKAWAY_BACK, 0.1), (1.02 * BREAKAWAY, 0.1)]),
    "at the upper stop": (dict(theta_R_start=o.P.theta_max, tau_M=0.64, tau_L=2.0),
                          [(0.05, 0.05), (-0.005, 0.05), (0.02, 0.05)]),
}


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def run(factory: PlantFactory, start: dict, schedule, tol: float = 1e-13, dt: float = 1e-4, **params):
    plant = factory.open()
    try:
        plant.initialize(solver__tolerance=tol, tau_R=schedule[0][0], adjGear__backlash=B, clamp__lever=1, **start,
                         **params)
        segments = run_segments(plant, schedule, dt)
        return segments, plant.get("solver.nEvents")
    finally:
        plant.close()


FMU_TOL = 1e-13
ORACLE_RTOL = {"ideal": 1e-13, "rated": 1e-11}  # Radau (rated) at 1e-13 takes 30 s a case


def oracle(segments, start: dict, p: o.Params):
    y0 = o.initial_state(start["theta_R_start"], start.get("phi_1_start", 0.0))
    segs = [(o.Inputs(start["tau_M"], start["tau_L"], s["tau_R"][0]), s["t"]) for s in segments]
    rtol = ORACLE_RTOL[p.drive]
    return o.CrankModel(p, rtol=rtol, atol=rtol * 1e-2).simulate_segments(y0, segs)


@pytest.mark.parametrize("drive", ["ideal", "rated"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_backlash_matches_oracle(factory, case, drive):
    start, schedule = CASES[case]
    segments, _ = run(factory, start, schedule, adjMotor__drive=1 if drive == "ideal" else 2)
    fmu = joined(segments)
    ref = oracle(segments, start, replace(P_L3, backlash=B, drive=drive))
    kinds = [name for _, name in ref.events]
    assert "engage" in kinds and "rest" in kinds
    assert np.array_equal(ref.t, fmu["t"])
    tols, ev = (FMU_TOL, ORACLE_RTOL[drive]), dict(t=ref.t, event_tol=FMU_EVENT_TOL)
    assert_within("theta_R", fmu["theta_R"], ref.y[4], tols, nominal=0.1, **ev)
    assert_within("theta_Rm", fmu["theta_Rm"], ref.y[6], tols, nominal=0.1, **ev)
    assert_within("w_R", fmu["w_Rm"] / o.P.N_R, ref.y[5], tols, nominal=1.0, **ev)
    assert_within("w_2", fmu["w_2"], ref.y[3], tols, nominal=1.0, **ev)
    assert_within("psi", fmu["psi"], ref.y[0] - ref.y[2], tols, nominal=1e-3, **ev)
    # Mode by mode: inside the play (gear_free) the oracle's motor is off the crank too.
    gap = ref.y[6] - ref.y[4]
    inside = np.abs(np.abs(gap) - B / 2) > 1e-9
    assert np.array_equal(fmu["gear_free"][inside] == 1.0, inside[inside])


def test_crank_is_held_while_the_motor_crosses_the_play(factory):
    """While the motor turns inside the play the crank does not move at all (bit for bit), the
    motor angle stays within +-backlash/2 of the crank, and the crank speed output is zero; the
    measured angle is the motor's (default sensorAt = motor) or the crank's."""
    start, schedule = CASES["reversals at 2 N.m"]
    for sensor in (1, 2):
        out = joined(run(factory, start, schedule, tol=1e-8, adjGear__sensorAt=sensor)[0])
        free = out["gear_free"] == 1.0
        assert 0.1 < np.mean(free) < 0.9
        runs = np.split(np.arange(len(free)), np.nonzero(np.diff(free.astype(int)))[0] + 1)
        for idx in runs:
            if free[idx[0]] and len(idx) > 2:
                assert np.all(out["theta_R"][idx] == out["theta_R"][idx[0]])
                assert np.ptp(out["theta_Rm"][idx]) > 0.0
        assert np.all(out["w_R"][free] == 0.0) and np.all(out["crank_stuck"][free] == 1.0)
        assert np.max(np.abs(out["theta_Rm"] - out["theta_R"])) <= B / 2 * (1 + 1e-12)
        assert np.max(np.abs(out["theta_Rm"] - out["theta_R"])) >= B / 2 * (1 - 1e-12)
        expected = out["theta_Rm"] if sensor == 1 else out["theta_R"]
        assert np.array_equal(out["theta_R_meas"], expected)


def test_energy_balance_with_backlash(factory):
    """test_plant_energy's run (crank moving, sticking, an end stop) with 1 deg of backlash: W_R is
    computed here from the motor angle theta_Rm; the balance closes within the same energy_bound (the
    FMU's tolerance on the run's largest energy), with the motor stopped dead when it meets the crank on its
    stop."""
    import test_plant_energy as energy

    residual, out = energy.balance(energy.run(factory, adjGear__backlash=B))
    assert np.any(out["gear_free"] == 1.0) and np.any(out["theta_R_stop"] != 0.0)
    assert np.max(np.abs(residual)) <= energy.energy_bound(out, 1e-10)
    assert np.max(np.abs(out["W_R"] - out["W_R_py"])) <= energy.energy_bound(out, 1e-10)


def test_fmu_state_carries_the_gear_and_drive_modes(factory):
    """A state taken while the motor is inside the play with the rated drive saturated restores
    bit for bit (the gear side, the play and the drive's branch are plain data in the snapshot)."""
    start, schedule = CASES["reversals at 2 N.m"]
    plant = factory.open()
    try:
        plant.initialize(solver__tolerance=1e-8, tau_R=0.3, adjGear__backlash=B, **start)
        run_segments(plant, [(0.3, 0.02), (-0.3, 0.0015)], 5e-4)
        assert plant.get("gear_free") == 1.0 and plant.get("drive_saturated") == 1.0
        state = plant.fmu.serializeFMUstate(plant.fmu.getFMUstate())
        t0 = plant.time
        first = joined(run_segments(plant, schedule, 1e-3))
        restored = plant.fmu.deSerializeFMUstate(state)
        plant.fmu.setFMUstate(restored)
        plant.time = t0
        second = joined(run_segments(plant, schedule, 1e-3))
    finally:
        plant.close()
    assert all(np.array_equal(first[k], second[k]) for k in first)
    assert np.any(first["gear_free"] == 0.0) and np.any(first["gear_free"] == 1.0)
