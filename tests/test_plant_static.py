"""Static values of MODEL_NOTES read back from the VSJPlant FMU's outputs after initialization.

The printed MODEL_NOTES numbers are rounded (l to 1 um, K to 0.1 N.m/rad, T_f to 1 mN.m): they are
checked to half a unit of their last digit. The oracle's closed forms are checked much tighter
(1e-12 relative): both evaluate the same formula in double precision."""
from __future__ import annotations

import math

import pytest

import plant_oracle as o
from plant_driver import PlantFactory

# MODEL_NOTES: theta_R (deg) -> l (mm), K (N.m/rad) at psi = 0
CRANK_TABLE = [(120, 9.680, 3901.1), (130, 12.535, 2286.2), (150, 19.041, 953.3), (170, 25.410, 516.2),
               (190, 30.272, 354.1)]


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def initial_outputs(factory: PlantFactory, **parameters: float) -> dict[str, float]:
    plant = factory.open()
    try:
        plant.initialize(**parameters)
        return plant.outputs() | {"K_min": plant.get("K_min"), "K_max": plant.get("K_max")}
    finally:
        plant.close()


@pytest.mark.parametrize("theta_deg, l_mm, K", CRANK_TABLE)
def test_length_and_stiffness_at_crank_angles(factory, theta_deg, l_mm, K):
    out = initial_outputs(factory, theta_R_start=math.radians(theta_deg))
    assert out["theta_R"] == pytest.approx(math.radians(theta_deg), rel=1e-15)
    assert abs(out["l"] * 1e3 - l_mm) <= 0.5e-3
    assert abs(out["K"] - K) <= 0.05
    # Same formula, independent code: agreement to rounding.
    assert out["l"] == pytest.approx(o.length(math.radians(theta_deg)), rel=1e-12)
    assert out["K"] == pytest.approx(o.stiffness(out["l"]), rel=1e-12)


def test_stiffness_range_and_paper_discrepancy(factory):
    out = initial_outputs(factory)
    assert abs(out["K_max"] - 3901.1) <= 0.05  # at 120 deg; the paper's 3968 needs l = 9.6 mm < l(120 deg)
    assert abs(out["K_min"] - 354.1) <= 0.05  # at 190 deg; the paper's 368 is reached at 187.3 deg
    assert o.length(o.P.theta_min) > 9.6e-3
    assert abs(o.stiffness(9.6e-3) - 3968.2) <= 0.05
    assert abs(o.stiffness(30.2e-3) - 355.9) <= 0.05
    assert abs(math.degrees(o.angle_for_stiffness(368.0)) - 187.3) <= 0.05
    assert abs(o.length(o.angle_for_stiffness(368.0)) * 1e3 - 29.74) <= 0.005


def test_corrected_denominator_is_the_one_implemented(factory):
    """The paper's printed (l^3 + 3 L^2) would give a very different K: the FMU must not use it."""
    out = initial_outputs(factory, theta_R_start=math.radians(150))
    l, p = out["l"], o.P
    printed = p.C / (l ** 3 + 3 * p.L ** 2)
    assert abs(out["K"] - printed) > 0.5 * out["K"]


def test_range_limits_psi_deflection_claim():
    """At the reducer's rated 25 N.m the deflection is at most 4.03 deg (Eq. 20), not Fig. 9's 8 deg."""
    assert abs(math.degrees(o.deflection_for_torque(25.0, 30.2e-3)) - 4.03) <= 0.005


@pytest.mark.parametrize("l_mm, T_f", [(9.6, 0.588), (30.2, 1.387)])
def test_friction_moment_closed_form(l_mm, T_f):
    assert abs(o.friction_moment(20.0, l_mm * 1e-3) - T_f) <= 0.0005


@pytest.mark.parametrize("target", ["30.2mm", "120deg", "150deg"])
def test_friction_moment_at_20_Nm_static_equilibrium(factory, target):
    """Crank held, joint in exact static equilibrium at |tau_J| = 20 N.m: tau_M N eta = tau_L, zero
    speed, psi from Eq. 20. The FMU's tau_f and F_B must equal Eqs. 28-29 at its own tau_J and l,
    before and after 0.2 s of stepping (the equilibrium must hold: no drift of psi or theta_R)."""
    theta = {"30.2mm": o.angle_for_length(30.2e-3), "120deg": math.radians(120),
             "150deg": math.radians(150)}[target]
    l = o.length(theta)
    psi = o.deflection_for_torque(20.0, l)
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=theta, phi_1_start=psi, tau_M=20.0 / (50 * 0.8), tau_L=20.0,
                         solver__tolerance=1e-10, clamp__lever=1)  # Eq. 29's lever L3, as the closed form
        for k in range(2):
            out = plant.outputs()
            assert out["tau_J"] == pytest.approx(20.0, rel=1e-9)
            assert out["crank_stuck"] == 1.0
            assert out["theta_R"] == theta
            assert out["F_B"] == pytest.approx(o.clamp_force(out["tau_J"], out["l"]), rel=1e-12)
            assert out["tau_f"] == pytest.approx(o.friction_moment(out["tau_J"], out["l"]), rel=1e-12)
            if target == "30.2mm":
                assert abs(out["tau_f"] - 1.387) <= 0.0005
            if k == 0:
                for _ in range(200):
                    plant.step(1e-3)
    finally:
        plant.close()
