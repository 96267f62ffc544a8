"""The electrical adjustment drive (adjMotor.drive = electrical, the FMU's default; docs/model.md section 2a):
a PM DC motor as an armature circuit L di/dt = v - R i - k w, torque k i, fed by a current-controlled
driver (i_ref = tau_R / k within +-i_max, PI current loop of bandwidth f_c, voltage clipped at +-V,
back-calculation anti-windup).

Oracles: the closed-form motor constants of the torque-speed line (k = V / w_noLoad, R = k V / tau_stall,
both readings of the rating); the independent scipy model (plant_oracle, DOP853 at rtol 1e-13) on a run
that saturates the voltage and the current both ways under load, with stick-slip; and, on the FMU's
recorded signals alone, the armature equation, the limits and the two energy integrals, each
checked by trapezoidal quadrature whose own error is bounded by Richardson's estimate (the
difference between the quadratures at dt and 2 dt, which exceeds the error of the one at dt)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import PlantFactory, joined, run_segments
from tolerances import FMU_EVENT_TOL, assert_within

EL = replace(o.P, drive="electrical")
THETA0 = math.radians(150)
# 0.5 N.m commands are beyond the current limit (0.2 N.m at the shaft): the motor accelerates at the
# current limit, then runs on the voltage limit near the no-load speed; the reversal regenerates, the
# small command and the zero command let the clamp friction stop and hold the crank.
SCHEDULE = {1: [(0.5, 0.1), (-0.5, 0.15), (0.1, 0.1), (0.0, 0.05)],
            2: [(0.05, 0.05), (-0.05, 0.08), (0.01, 0.05)]}
READING = {1: EL, 2: replace(EL, rating_at="gearbox")}


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def electrical_run(factory: PlantFactory, reading: int, dt: float = 1e-4, tol: float = 1e-12, **params):
    plant = factory.open()
    try:
        schedule = SCHEDULE[reading]
        plant.initialize(theta_R_start=THETA0, tau_M=0.64, tau_L=2.0, tau_R=schedule[0][0], solver__tolerance=tol,
                         adjMotor__ratingAt=reading, **params)
        return run_segments(plant, schedule, dt)
    finally:
        plant.close()


@pytest.mark.parametrize("reading", [1, 2])
def test_motor_constants_follow_from_the_rating(factory, reading):
    """k_eff, R_eff, i_max_eff are the PM motor through the rated torque-speed line at the supply V: no-load
    speed V / k, stall torque k V / R, current limit tau_max / k. The evidence of docs/model.md section 2a:
    the back-EMF damping k^2 / R and the mechanical time constant J_R R / k^2 under each reading, against
    Table 5's B_R = 7.4e-5 N.m.s/rad."""
    p = READING[reading]
    plant = factory.open()
    try:
        plant.initialize(adjMotor__ratingAt=reading)
        got = {n: plant.get(f"adjMotor.{n}") for n in ("k_eff", "R_eff", "i_max_eff", "w_noLoad_shaft", "tau_stall",
                                                       "tau_max", "V")}
    finally:
        plant.close()
    assert got["w_noLoad_shaft"] == pytest.approx(p.w_noload_shaft, rel=1e-15)
    assert got["V"] / got["k_eff"] == pytest.approx(got["w_noLoad_shaft"], rel=1e-14)
    assert got["k_eff"] * got["V"] / got["R_eff"] == pytest.approx(got["tau_stall"], rel=1e-14)
    assert got["k_eff"] * got["i_max_eff"] == pytest.approx(got["tau_max"], rel=1e-14)
    for name, ref in (("k_eff", p.k), ("R_eff", p.R), ("i_max_eff", p.current_max)):
        assert got[name] == pytest.approx(ref, rel=1e-13), name
    damping, tau_mech = got["k_eff"] ** 2 / got["R_eff"], p.J_R * got["R_eff"] / got["k_eff"] ** 2
    if reading == 1:  # motor shaft: back-EMF damping 370 x B_R, a mechanical time constant of 0.11 ms
        assert damping == pytest.approx(0.02727, rel=1e-3) and tau_mech == pytest.approx(1.100e-4, rel=1e-3)
    else:             # gearbox output: k^2 / R within 30 % of B_R, 32 ms
        assert damping == pytest.approx(p.B_R, rel=0.3) and tau_mech == pytest.approx(0.0316, rel=1e-2)


@pytest.mark.parametrize("reading", [1, 2])
def test_electrical_drive_matches_oracle(factory, reading):
    """FMU at solver.tolerance 1e-12 against the oracle at rtol 1e-13: every state within tolerances.bound of
    the two tolerances and its scale plus the FMU's nominal (model.c: 0.1 rad for theta_R, 1 rad/s for the
    speeds, 1e-3 rad for psi, 1 A for the current), plus the 1e-12 s event location of the run's stick-slip
    (the current moves at up to i_max per 0.16 ms there), as test_plant_backlash's comparisons."""
    segments = electrical_run(factory, reading)
    out, p = joined(segments), READING[reading]
    ref = o.CrankModel(p, rtol=1e-13, atol=1e-15).simulate_segments(
        o.initial_state(THETA0), [(o.Inputs(0.64, 2.0, s["tau_R"][0]), s["t"]) for s in segments])
    assert np.array_equal(ref.t, out["t"])
    tols, ev = (1e-12, 1e-13), dict(t=ref.t, event_tol=FMU_EVENT_TOL)
    assert_within("theta_R", out["theta_R"], ref.y[4], tols, nominal=0.1, **ev)
    assert_within("w_R", out["w_Rm"] / o.P.N_R, ref.y[5], tols, nominal=1.0, **ev)
    assert_within("w_2", out["w_2"], ref.y[3], tols, nominal=1.0, **ev)
    assert_within("psi", out["psi"], ref.y[0] - ref.y[2], tols, nominal=1e-3, **ev)
    assert_within("i_M", out["i_M"], ref.y[7], tols, nominal=1.0, **ev)
    # the run is what the test is about: voltage saturation, the current limit, sticking and sliding
    assert np.max(np.abs(out["v_M"])) == p.V if reading == 1 else np.max(np.abs(out["v_M"])) > 0.2 * p.V
    assert np.any(out["crank_stuck"] == 1.0) and np.any(out["crank_stuck"] == 0.0)
    assert np.any(np.abs(out["i_M"]) >= (1 - 1e-9) * p.current_max)


def trapezoid(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (y[1:] + y[:-1]))])


def quadrature_with_bound(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Running trapezoid integral on the samples (at even indices) and the bound of its error: the
    largest difference from the trapezoid on every second sample (Richardson: the error of the fine
    one is about a third of that difference)."""
    fine, coarse = trapezoid(t, y)[::2], trapezoid(t[::2], y[::2])
    return fine, float(np.max(np.abs(fine - coarse)))


def check_segment_identities(s: dict[str, np.ndarray], p: o.Params, k: float, R: float) -> None:
    t, i, v, w = s["t"], s["i_M"], s["v_M"], s["w_Rm"]
    # the armature equation in integral form: L (i - i0) = int (v - R i - k w) dt
    integral, bound = quadrature_with_bound(t, v - R * i - k * w)
    assert np.max(np.abs(p.L_a * (i[::2] - i[0]) - integral)) <= bound + 1e-12
    # W_el and E_cu are the integrals of v i and R i^2
    for name, integrand in (("W_el", v * i), ("E_cu", R * i * i)):
        integral, bound = quadrature_with_bound(t, integrand)
        assert np.max(np.abs(s[name][::2] - s[name][0] - integral)) <= bound + 1e-12, name


@pytest.mark.parametrize("reading", [1, 2])
def test_armature_limits_and_energy_integrals_hold_on_the_recorded_signals(factory, reading):
    """fmpy on the plant alone, 10 us samples: v = R i + L di/dt + k w (integral form), |v| <= V exactly,
    |i| <= i_max plus the current loop's lag to the back-EMF ramp (k |dw/dt| / Ki, which the loop releases
    as an overshoot when the motor sticks), W_el = int v i and E_cu = int R i^2 (per constant-command
    segment, from its second sample: the voltage jumps with the command, so no quadrature straddles a
    command change). The
    electrical energy closes with the mechanical: W_el - E_cu - L i^2 / 2 = int k i w (the work W_R of the
    torque k i on the shaft, tau_R_dist = 0)."""
    p = READING[reading]
    segments = electrical_run(factory, reading, dt=1e-5, tol=1e-12)
    out = joined(segments)
    k, R = p.k, p.R
    for s in segments:
        # a segment's first sample is the previous one's last, recorded under the old command (whose
        # voltage it shows); the Richardson pair needs an odd number of samples
        s = {name: a[1:] for name, a in s.items()}
        if len(s["t"]) % 2 == 0:
            s = {name: a[:-1] for name, a in s.items()}
        check_segment_identities(s, p, k, R)
    assert np.max(np.abs(out["v_M"])) <= p.V
    dw_dt = np.max(np.abs(np.diff(out["w_Rm"]) / np.diff(out["t"])))
    assert np.max(np.abs(out["i_M"])) <= p.current_max + k * dw_dt / (2 * math.pi * p.f_c * R)
    mech = out["W_el"] - out["E_cu"] - 0.5 * p.L_a * (out["i_M"] ** 2 - out["i_M"][0] ** 2)
    assert np.max(np.abs(mech - out["W_R"])) <= 1e-9 * np.max(np.abs(out["W_el"]))
    assert np.max(np.abs(out["W_R"])) > 1e3 * 1e-9 * np.max(np.abs(out["W_el"]))  # the motor does work


def test_energy_balance_closes_with_the_electrical_drive(factory):
    """The mechanical balance of test_plant_energy with W_R the FMU's integral of k i w: it closes to 1e-10
    W_M at solver.tolerance 1e-10 (the bound of the other drives)."""
    import test_plant_energy as energy

    segments = electrical_run(factory, 1, dt=1e-4, tol=1e-10)
    residual, out = energy.balance(segments, W_R=np.concatenate([s["W_R"] for s in segments]))
    assert np.max(np.abs(residual)) <= 1e-10 * out["W_M_py"][-1]


def test_a_held_crank_keeps_its_current_loop_running(factory):
    """The joint at rest carrying 2 N.m (clamp friction 0.011 N.m at the motor), tau_R = 5 mN.m below it:
    the crank stays held bit for bit, while the current settles on tau_R / k as the loop's first-order
    lag (after 5 time constants 1 / (2 pi f_c): 1 - e^-5 of the step; to 1e-6 of it, the solver tolerance
    1e-10 with margin)."""
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=THETA0, tau_L=2.0, tau_M=2.0 / (o.P.N * o.P.eta), tau_R=0.0,
                         phi_1_start=o.deflection_for_torque(2.0, o.length(THETA0)), solver__tolerance=1e-10)
        plant.set(tau_R=0.005)
        t = np.arange(0, 6) * 5 / (2 * math.pi * EL.f_c)
        out = plant.run(t)
    finally:
        plant.close()
    assert np.all(out["theta_R"] == THETA0) and np.all(out["crank_stuck"] == 1.0)
    i_ref = 0.005 / EL.k
    assert abs(out["i_M"][1] - i_ref * (1 - math.exp(-5))) <= 1e-6 * i_ref
    assert abs(out["i_M"][-1] - i_ref) <= 1e-6 * i_ref


def test_state_restore_carries_the_armature_and_the_current_loop(factory):
    """fmi2GetFMUstate / SetFMUstate and serialization in the middle of a current transient (the loop and the
    voltage saturating, the crank sliding): the continuation is bit for bit, so the current, the loop's
    integrator and the electrical energies are in the state."""
    names = ["i_M", "v_M", "W_el", "E_cu", "theta_R", "w_Rm"]

    def continue_run(plant, t0: float) -> list[float]:
        values = []
        for k in range(30):
            plant.fmu.doStep(currentCommunicationPoint=t0 + k * 1e-4, communicationStepSize=1e-4)
            values += [plant.get(n) for n in names]
        return values

    plant = factory.open()
    try:
        plant.initialize(theta_R_start=THETA0, tau_M=0.64, tau_L=2.0, tau_R=0.5, solver__tolerance=1e-8)
        for k in range(20):
            plant.fmu.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
        plant.set(tau_R=-0.5)  # reversal: current and voltage in transient
        plant.fmu.doStep(currentCommunicationPoint=20e-4, communicationStepSize=1e-4)
        state = plant.fmu.getFMUstate()
        data = plant.fmu.serializeFMUstate(state)
        first = continue_run(plant, 21e-4)
        plant.fmu.setFMUstate(state)
        again = continue_run(plant, 21e-4)
        restored = plant.fmu.deSerializeFMUstate(data)
        plant.fmu.setFMUstate(restored)
        third = continue_run(plant, 21e-4)
        plant.fmu.freeFMUstate(state)
        plant.fmu.freeFMUstate(restored)
    finally:
        plant.close()
    assert first == again == third
    assert len(set(first[0::len(names)])) > 10  # the current moved over the continuation
