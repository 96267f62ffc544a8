"""The rated adjustment drive (adjMotor.drive = rated): a permanent-magnet DC motor
with a current limit and a back-EMF line through Table 1's rating (docs/model.md, section 2).

Against the independent oracle (plant_oracle: np.clip of the two limit lines, Radau at rtol 1e-11, as
the voltage-limited branch adds a fast pole of about 0.1 ms: plant_oracle.stiff_safe_method; the FMU at
solver.tolerance 1e-12): every signal within tolerances.bound of the two tolerances and the signal's
scale (the drive's saturation switches are not events of either solver). The envelope is checked on the recorded outputs
of runs that saturate in both directions, and a closed-loop crank step against the closed-form
rise-time bound of the speed limit."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import plant_oracle as o
from fmu_helpers import Slave
from plant_driver import PlantFactory, joined, run_segments
from tolerances import assert_within

RATED = replace(o.P, drive="rated")
FMU_TOL, ORACLE_RTOL = 1e-12, 1e-11
THETA0 = math.radians(150)
# +-0.5 N.m commands beyond the 0.2 N.m current limit, and 0.15 N.m inside it: the crank runs up
# and down at the speed limit (voltage branch) after accelerating at the current limit.
SCHEDULE = [(0.5, 0.12), (-0.5, 0.25), (0.15, 0.2)]


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def rated_run(factory: PlantFactory, schedule=SCHEDULE, dt: float = 1e-4, tol: float = FMU_TOL, **params):
    params = {"adjMotor__drive": 2} | params
    plant = factory.open()
    try:
        # the first command is set at initialization: outputs are computed there and after each step
        plant.initialize(theta_R_start=THETA0, tau_M=0.64, tau_L=2.0, tau_R=schedule[0][0], solver__tolerance=tol,
                         **params)
        return run_segments(plant, schedule, dt)
    finally:
        plant.close()


def oracle_run(segments, p: o.Params = RATED, psi0: float = 0.0, tau_M: float = 0.64, tau_L: float = 2.0):
    segs = [(o.Inputs(tau_M, tau_L, s["tau_R"][0]), s["t"]) for s in segments]
    return o.CrankModel(p, rtol=ORACLE_RTOL, atol=ORACLE_RTOL * 1e-2).simulate_segments(o.initial_state(THETA0, psi0),
                                                                                       segs)


def test_rated_point_lies_on_the_torque_speed_line(factory):
    """Calculated parameters for both readings of the rating: tau_max = currentLimit * rated torque at
    the shaft; tau_stall from the line through (w_rated, rated torque) and (w_noLoad, 0)."""
    for reading, p in ((1, RATED), (2, replace(RATED, rating_at="gearbox"))):
        plant = factory.open()
        try:
            plant.initialize(adjMotor__ratingAt=reading, adjMotor__drive=2)
            tau_max, tau_stall = plant.get("adjMotor.tau_max"), plant.get("adjMotor.tau_stall")
            w0, w_r = plant.get("adjMotor.w_noLoad"), plant.get("adjMotor.w_rated")
            plant_w0 = plant.get("adjMotor.w_noLoad_shaft")
        finally:
            plant.close()
        rated = 0.2 if reading == 1 else 0.2 / (19 * 0.8)
        assert tau_max == pytest.approx(rated, rel=1e-15) and tau_max == pytest.approx(p.tau_max, rel=1e-15)
        assert tau_stall == pytest.approx(p.tau_stall, rel=1e-14)
        assert tau_stall * (1 - w_r / w0) == pytest.approx(rated, rel=1e-13)
        assert w_r * 30 / math.pi == pytest.approx(395.0, rel=1e-14) and w0 * 30 / math.pi == pytest.approx(465.0)
        # the speeds are read where the torque is: at the gearbox output the motor turns N_R times faster
        assert plant_w0 == pytest.approx(w0 * (1 if reading == 1 else 19), rel=1e-15)


def test_no_load_speed_must_exceed_the_rated_speed(factory):
    plant = factory.open()
    try:
        plant.set(adjMotor__w_noLoad=40.0)
        with pytest.raises(Exception):
            plant.initialize()
        assert any("adjMotor.w_noLoad" in m for m in plant.errors())
    finally:
        plant.fmu.freeInstance()


def test_rated_drive_matches_oracle(factory):
    segments = rated_run(factory)
    fmu, ref = joined(segments), oracle_run(segments)
    assert np.array_equal(ref.t, fmu["t"])
    tols = (FMU_TOL, ORACLE_RTOL)
    assert_within("theta_R", fmu["theta_R"], ref.y[4], tols, nominal=0.1)
    assert_within("w_R", fmu["w_Rm"] / o.P.N_R, ref.y[5], tols, nominal=1.0)
    assert_within("w_2", fmu["w_2"], ref.y[3], tols, nominal=1.0)
    assert_within("psi", fmu["psi"], ref.y[0] - ref.y[2], tols, nominal=1e-3)
    # The run is one of saturation: the speed limit, not the command, sets the crank's speed.
    assert np.max(np.abs(fmu["w_R"])) > 0.98 * o.P.w_noload / o.P.N_R
    assert np.mean(fmu["drive_saturated"]) > 0.9


ENVELOPE_CASES = {
    "rating at the motor shaft": ({}, SCHEDULE, RATED),
    # torque and speeds at the gearbox output: the motor's no-load speed is 19 x 465 r/min, which the
    # 13 mN.m motor cannot reach within the crank's 70 deg stroke (about 4 rad of crank travel needed):
    # the envelope holds, but only its current limit is reached
    "rating at the gearbox output": ({"adjMotor__ratingAt": 2}, [(0.05, 0.03), (-0.05, 0.05), (0.01, 0.03)],
                                     replace(RATED, rating_at="gearbox")),
    "current limit 2 x rated": ({"adjMotor__currentLimit": 2.0}, [(0.5, 0.1), (-0.5, 0.2), (0.3, 0.1)],
                                replace(RATED, current_limit=2.0)),
}


@pytest.mark.parametrize("case", sorted(ENVELOPE_CASES))
def test_envelope_holds_on_the_recorded_outputs(factory, case):
    """Every sample: |w_Rm| <= w_noLoad, tau_Rm within the envelope recomputed here from w_Rm, tau_Rm the
    command clipped to it, drive_saturated exactly when clipped; and the run saturates on both the
    current limit and the back-EMF line, in both directions."""
    params, schedule, p = ENVELOPE_CASES[case]
    out = joined(rated_run(factory, schedule, tol=1e-8, **params))
    w, tau, cmd = out["w_Rm"], out["tau_Rm"], out["tau_R"]
    lo, hi = np.array([o.drive_envelope(x, p) for x in w]).T
    assert np.max(np.abs(w)) <= p.w_noload_shaft * (1 + 1e-12)
    assert np.allclose(out["tau_Rm_max"], hi, rtol=1e-12, atol=1e-15)
    assert np.allclose(out["tau_Rm_min"], lo, rtol=1e-12, atol=1e-15)
    assert np.all(out["tau_Rm_min"] <= tau) and np.all(tau <= out["tau_Rm_max"])
    assert np.array_equal(tau, np.clip(cmd, out["tau_Rm_min"], out["tau_Rm_max"]))
    assert np.array_equal(out["drive_saturated"] == 1.0, tau != cmd)
    sat = out["drive_saturated"] == 1.0
    for sign in (1, -1):
        side = sat & (sign * cmd > 0)
        assert np.any(side & (sign * tau == p.tau_max)), "current limit not reached"
        if p.rating_at == "gearbox":
            continue
        assert np.any(side & (sign * tau < p.tau_max - 1e-3 * p.tau_max)), "back-EMF line not reached"
        assert np.max(sign * w) > 0.9 * p.w_noload_shaft


def test_ideal_drive_is_not_speed_limited(factory):
    """The same commands on the ideal drive run the motor far beyond the no-load speed (so the bound
    above is a property of the rated drive, not of the run)."""
    out = joined(rated_run(factory, tol=1e-8, adjMotor__drive=1))
    assert np.max(np.abs(out["w_Rm"])) > 3 * o.P.w_noload
    assert np.array_equal(out["tau_Rm"], out["tau_R"]) and not np.any(out["drive_saturated"])


def delivered_work(segments: list[dict], p: o.Params, torque: str = "tau_Rm", stride: int = 1) -> float:
    """Trapezoidal integral of torque * w_Rm over each constant-command segment. A segment's first
    sample is the previous segment's last (delivered under the old command): its torque under the new
    command is recomputed here from the envelope, so that the integrand has no jump inside an interval."""
    total = 0.0
    for s in segments:
        tau = s[torque].copy()
        if torque == "tau_Rm":
            tau[0] = np.clip(s["tau_R"][0], *o.drive_envelope(s["w_Rm"][0], p))
        power = tau * s["w_Rm"]
        keep = np.unique(np.r_[np.arange(0, len(power), stride), len(power) - 1])  # every stride-th, and the end
        t, power = s["t"][keep], power[keep]
        total += float(np.sum(0.5 * np.diff(t) * (power[1:] + power[:-1])))
    return total


def test_energy_balance_books_the_clipped_torque(factory):
    """W_R is the work of the delivered (clipped) torque: it matches the trapezoidal integral of the
    recorded tau_Rm w_Rm sampled at 10 us within that quadrature's own error (estimated from the run: the
    trapezoid at 10 us against the one at 20 us differs by 3x the 10 us one's error where the power is smooth,
    by about its error at the envelope's kinks; so twice that difference, plus the integration's bound), is far
    from the work the command would do, and with it the balance closes within energy_bound."""
    import test_plant_energy as energy

    segments = rated_run(factory, dt=1e-5, tol=1e-10)
    residual, out = energy.balance(segments, W_R=np.concatenate([s["W_R"] for s in segments]))
    assert np.max(np.abs(residual)) <= energy.energy_bound(out, 1e-10)
    W_R = segments[-1]["W_R"][-1]
    fine, coarse = delivered_work(segments, RATED), delivered_work(segments, RATED, stride=2)
    quadrature = 2.0 * abs(fine - coarse)
    assert 0.0 < quadrature < 1e-3 * abs(W_R)  # the 10 us samples resolve the power (else the check is void)
    assert abs(fine - W_R) <= quadrature + energy.energy_bound(out, 1e-10)
    assert abs(delivered_work(segments, RATED, torque="tau_R") - W_R) > 0.5 * abs(W_R)


# ---------------------------------------------------------------- a crank step in closed loop

def crossing(t: np.ndarray, x: np.ndarray, level: float) -> float:
    i = int(np.argmax(x >= level))
    return float(t[i - 1] + (level - x[i - 1]) / (x[i] - x[i - 1]) * (t[i] - t[i - 1]))


@pytest.mark.parametrize("height_deg", [10.0, -10.0])
def test_crank_step_rise_time_respects_the_speed_limit(plant_dir, controller_dir, signal_dir, height_deg):
    """The crank cannot turn faster than w_noLoad / N_R, so a step of height h needs at least
    0.8 |h| N_R / w_noLoad = 54.5 ms from 10 % to 90 % (closed form). The paper's idealised controller
    (ideal-fast gains, tuned on the ideal drive; no slew limit, ideal sensors, no delay) on the rated drive:
    the rise time respects the bound and is within 30 % of it (the loop runs at the speed limit); on the
    ideal drive the same loop beats the bound, so the bound is a property of the drive."""
    from controller_config import ideal_controller
    from test_closed_loop import closed_loop

    fmus = {"VSJPlant": plant_dir, "VSJStiffnessController": controller_dir, "VSJSignal": signal_dir}
    theta0, height, t_step = math.radians(135), math.radians(height_deg), 0.5
    bound = 0.8 * abs(height) * o.P.N_R / o.P.w_noload
    rise = {}
    for drive in (1, 2):
        tr = closed_loop(fmus, 1.0, cmd=dict(mode=2, offset=theta0, stepHeight=height, stepTime=t_step),
                         ctrl={**ideal_controller("ideal-fast"), "mode": 2, "theta_R": theta0, "theta_R_cmd": theta0},
                         plant={"theta_R_start": theta0, "adjMotor.drive": drive})
        after = tr.t >= t_step
        x = (tr.theta_R[after] - theta0) / height
        rise[drive] = crossing(tr.t[after], x, 0.9) - crossing(tr.t[after], x, 0.1)
    assert bound == pytest.approx(0.0545, abs=5e-5)
    assert bound <= rise[2] <= 1.3 * bound, rise
    assert rise[1] < 0.5 * bound, rise
