"""Energy balance of the VSJPlant over a run with a moving crank (stick-slip, end stops) and load:

    E_kin + E_spring - (initial)  =  W_M + W_R - W_L - E_diss + W_param

E_kin and E_spring are computed here from the outputs w_1, w_2, w_R, psi, l (not the FMU's own
E_kin/E_spring); W_M, W_L and W_R are computed here from the angles, since the inputs are piecewise
constant (W_M = tau_M N phi_1, W_L = tau_L phi_2, W_R = sum tau_R N_R d theta_R). Only E_diss and
W_param come from the FMU's integrated outputs, so the balance checks them.

Tolerance (energy_bound): the balance holds exactly for the true solution; the FMU's states and its integrated
E_diss / W_param each carry a global error of at most tolerances.GLOBAL_GAIN x solver.tolerance x their scale,
and every energy here is at most the motor's work W_M (tolerances.py says why). A term left out or mis-signed
moves the residual by far more: W_param without the reaction is 1e5 x solver.tolerance x W_M.
With clamp.springReaction (the default) the bent bar pushes the slider and the crank does the work of
changing l: the balance closes with W_param = 0. Without it (the paper's Eq. 30, no reaction force on
the slider) the crank does not feel this exchange; W_param reports it, and it is not small here.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import IDEAL_DRIVE, PlantFactory, run_segments
from tolerances import bound

TAU_M, TAU_L = 0.64, 2.0
SEGMENT = 0.15  # s, tau_R switches sign every segment
TAU_R = 0.06    # N.m at the adjustment motor: well above breakaway at ~2 N.m joint torque


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def run(factory: PlantFactory, efficiency_mode: int = 1, tol: float = 1e-10,
        **parameters: float | int) -> list[dict[str, np.ndarray]]:
    """Eight segments of 0.15 s with piecewise-constant tau_R (plant_driver.run_segments: each segment's
    first sample repeats the previous segment's last one), from the crank at 150 deg with the ideal
    drive; `parameters` on top (the backlash and friction tests run the same balance with theirs)."""
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=math.radians(150), tau_M=TAU_M, tau_L=TAU_L, solver__tolerance=tol,
                         reducer__efficiencyMode=efficiency_mode, **(IDEAL_DRIVE | parameters))
        schedule = [(TAU_R if k % 2 == 0 else -TAU_R, SEGMENT) for k in range(8)]
        schedule[5] = (0.003, SEGMENT)  # small drive: the crank sticks and stays
        return run_segments(plant, schedule, SEGMENT / 150)
    finally:
        plant.close()


def energy_bound(out: dict[str, np.ndarray], tol: float) -> float:
    """The largest residual (or difference of two work integrals) the integration error allows: W_M, the
    largest energy of the run, as the scale of the FMU's tolerance `tol` (it is the only integrator here: the
    work integrals computed here are exact for the recorded angles, the inputs being piecewise constant)."""
    return bound(out["W_M_py"], (tol,))


def balance(segments: list[dict[str, np.ndarray]], W_R: np.ndarray | None = None, tau_M: float = TAU_M,
            tau_L: float = TAU_L) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Residual of the balance. W_R defaults to the work of a piecewise-constant motor torque tau_R
    from the motor angle (theta_Rm, which is theta_R without backlash); a clipped (rated) drive passes
    its own W_R."""
    p = o.P
    out = {k: np.concatenate([s[k] for s in segments]) for k in segments[0]}
    if W_R is None:
        W_R = np.concatenate([np.cumsum(np.r_[0.0, np.diff(s["theta_Rm"])]) * s["tau_R"] * p.N_R for s in segments])
        offsets = np.cumsum([0.0] + [s["tau_R"][0] * p.N_R * (s["theta_Rm"][-1] - s["theta_Rm"][0]) for s in segments])
        W_R += np.concatenate([np.full(len(s["t"]), offsets[i]) for i, s in enumerate(segments)])
    E_kin = 0.5 * (p.J_M * (p.N * out["w_1"]) ** 2 + p.J_2 * out["w_2"] ** 2 + p.J_R * out["w_Rm"] ** 2)
    E_spring = o.spring_energy(out["l"], out["psi"])
    W_M = tau_M * p.N * (out["phi_1"] - out["phi_1"][0])
    W_L = tau_L * (out["phi_2"] - out["phi_2"][0])
    stored = E_kin + E_spring - E_kin[0] - E_spring[0]
    residual = stored - (W_M + W_R - W_L - out["E_diss"] + out["W_param"])
    return residual, out | {"W_M_py": W_M, "W_L_py": W_L, "W_R_py": W_R, "E_kin_py": E_kin,
                            "E_spring_py": E_spring}


@pytest.mark.parametrize("reaction", [True, False])
@pytest.mark.parametrize("efficiency_mode", [1, 2])
def test_energy_balance(factory, efficiency_mode, reaction):
    residual, out = balance(run(factory, efficiency_mode, clamp__springReaction=reaction))
    W_M, limit = out["W_M_py"][-1], energy_bound(out, 1e-10)
    # The run must exercise what the balance is about: a moving crank, sticking and an end stop.
    assert np.ptp(out["theta_R"]) > math.radians(20)
    assert np.any(out["crank_stuck"] == 1.0) and np.any(out["crank_stuck"] == 0.0)
    assert np.any(out["theta_R_stop"] != 0.0)
    assert np.max(np.abs(residual)) <= limit
    if reaction:  # the crank does the work of changing l: nothing is left unbalanced
        assert np.all(out["W_param"] == 0.0)
    else:  # W_param is a real term: leaving it out would break the balance far beyond the bound
        assert np.ptp(out["W_param"]) > 100 * limit
    # The independent work integrals agree with the FMU's own.
    assert np.max(np.abs(out["W_M"] - out["W_M_py"])) <= limit
    assert np.max(np.abs(out["W_L"] - out["W_L_py"])) <= limit
    assert np.max(np.abs(out["W_R"] - out["W_R_py"])) <= limit
    # the same closed forms of the same states in C and numpy: rounding only (a few hundred operations,
    # each at most eps = 2.2e-16 relative of an energy of at most W_M), so 1e4 eps of W_M
    assert np.max(np.abs(out["E_kin"] - out["E_kin_py"])) <= 1e4 * np.finfo(float).eps * W_M
    assert np.max(np.abs(out["E_spring"] - out["E_spring_py"])) <= 1e4 * np.finfo(float).eps * W_M
    assert np.allclose(out["l"], o.length(out["theta_R"]), rtol=1e-13, atol=0)
    if efficiency_mode == 2:
        # Direction-aware efficiency only ever loses energy: E_diss never decreases.
        assert np.all(np.diff(out["E_diss"]) >= -limit)


def test_constant_efficiency_divisor_can_create_energy(factory):
    """Documented consequence of Eq. 30's T_1/(N eta): when power flows back through the reducer
    (T_1 w_1 < 0) the 'loss' term T_1 w_1 (1/eta - 1) is negative, so E_diss decreases somewhere.
    efficiencyMode 2 fixes that (test above). Here: a decelerating run from 10 rad/s with tau_M = 0."""
    plant = factory.open()
    try:
        plant.initialize(w_1_start=10.0, w_2_start=10.0, tau_L=5.0, solver__tolerance=1e-10)
        out = plant.run(np.linspace(0.0, 0.5, 501))
    finally:
        plant.close()
    assert np.any(np.diff(out["E_diss"]) < 0.0)


def test_balance_detects_a_wrong_loss(factory):
    """The balance is sensitive: dropping the module damping loss B psi'^2 breaks it by far more
    than the tolerance (so a sign or term error in E_diss would be caught)."""
    segments = run(factory, 1)
    residual, out = balance(segments)
    t = np.concatenate([s["t"] for s in segments])
    w_psi = out["w_1"] - out["w_2"]
    module_loss = np.concatenate([[0.0], np.cumsum(0.5 * (w_psi[1:] ** 2 + w_psi[:-1] ** 2) * np.diff(t))]) * 0.095
    assert module_loss[-1] > 1e3 * np.max(np.abs(residual))
    assert module_loss[-1] > 100 * energy_bound(out, 1e-10)  # and the bound would see it


def test_energy_balance_through_deflection_stop_contact(factory):
    """Load beyond the bar's capacity at 8 deg: psi runs into the elastic stop (contact, overshoot,
    release and re-contact while it rings). The stop's stored energy 1/2 stop.c pen^2 is computed
    here from psi; its damping and the energy lost when the push would turn into a pull are in E_diss."""
    p = o.P
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=p.theta_max, tau_M=0.3, tau_L=80.0, solver__tolerance=1e-10)
        out = plant.run(np.linspace(0.0, 0.5, 2001))
    finally:
        plant.close()
    assert np.any(out["psi_stop"] != 0.0)
    pen = np.where(out["psi_stop"] != 0.0, np.maximum(np.abs(out["psi"]) - p.psi_max, 0.0), 0.0)
    E_kin = 0.5 * (p.J_M * (p.N * out["w_1"]) ** 2 + p.J_2 * out["w_2"] ** 2)
    E_spring = o.spring_energy(out["l"], out["psi"]) + 0.5 * 1e5 * pen ** 2
    W_M = 0.3 * p.N * (out["phi_1"] - out["phi_1"][0])
    W_L = 80.0 * (out["phi_2"] - out["phi_2"][0])
    residual = E_kin + E_spring - E_kin[0] - E_spring[0] - (W_M - W_L - out["E_diss"])
    assert np.all(out["W_param"] == 0.0) and np.all(out["W_R"] == 0.0)
    # the load's work is the run's largest energy here; the stop's kink max(0, ...) is not located, but the
    # step control keeps each step's error within the tolerance all the same
    assert np.max(np.abs(residual)) <= bound(W_L, (1e-10,))
