"""VSJPlant's K_start (issue 26): the plant starts the crank at the angle of a given stiffness, solved by the FMU
(Eq. 22 inverted for l at the initial psi, then Eq. 27 between the end stops) and checked against the oracle's own
inversion (tests/plant_oracle.py: brentq on the same equations, written separately).

Tolerances: the FMU's Newton iterations stop at a relative step of 1e-15 (l) and 1e-15 rad (theta_R), the
oracle's brentq at xtol 1e-15/1e-16; the two agree to a few ulps of K ~ 1e3 and theta ~ 2.5 rad. 1e-12 relative
leaves three orders of magnitude for the rounding of Eqs. 22/27 (whose condition number near the stops is ~10)."""
from __future__ import annotations

import math

import pytest

import plant_oracle as o
from plant_driver import PlantFactory
from test_plant_fmi import expect_error

REL = 1e-12  # the two inversions agree to rounding (module docstring)


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def started(factory: PlantFactory, **parameters: float) -> dict[str, float]:
    plant = factory.open()
    try:
        plant.initialize(**parameters)
        return plant.outputs()
    finally:
        plant.close()


@pytest.mark.parametrize("K", [360.0, 1500.0, 2500.0, 3900.0])
def test_k_start_starts_at_that_stiffness(factory, K):
    out = started(factory, K_start=K)
    assert out["K"] == pytest.approx(K, rel=REL)
    assert out["theta_R"] == pytest.approx(o.angle_for_stiffness(K), rel=REL)
    assert out["psi"] == 0.0


@pytest.mark.parametrize("psi0", [0.05, -0.1])
def test_k_start_is_the_stiffness_at_the_initial_deflection(factory, psi0):
    """K = C cos(psi) / (l^3 + 3 L l^2): at psi0 != 0 the crank sits at a shorter l than at psi = 0."""
    K = 1500.0
    out = started(factory, K_start=K, phi_1_start=psi0)
    assert out["psi"] == pytest.approx(psi0, rel=1e-15)
    assert out["K"] == pytest.approx(K, rel=REL)
    assert out["theta_R"] == pytest.approx(o.angle_for_length(o.length_for_stiffness(K, psi0)), rel=REL)
    assert out["theta_R"] < o.angle_for_stiffness(K)  # cos(psi0) < 1: more stiffness from the geometry


def test_k_start_wins_over_theta_r_start(factory):
    """Both given: K_start decides (model.toml says so), also when theta_R_start lies outside the stops."""
    for theta in (math.radians(170.0), math.radians(100.0)):
        out = started(factory, K_start=1500.0, theta_R_start=theta)
        assert out["K"] == pytest.approx(1500.0, rel=REL)


def test_without_k_start_theta_r_start_decides(factory):
    out = started(factory, theta_R_start=math.radians(170.0))
    assert out["theta_R"] == math.radians(170.0)


@pytest.mark.parametrize("K, psi0", [(350.0, 0.0), (3905.0, 0.0), (3900.0, 0.1)])
def test_k_start_beyond_the_stops_is_refused(factory, K, psi0):
    """K_min = 354.1, K_max = 3901.1 N.m/rad at psi = 0 (test_plant_static); at psi = 0.1 rad K_max shrinks by
    cos(0.1) to 3881.6, so 3900 is out of reach there."""
    plant = factory.open()
    try:
        expect_error(plant, lambda: plant.initialize(K_start=K, phi_1_start=psi0),
                     "K_start = %g N.m/rad is outside the stiffness the crank end stops allow" % K)
    finally:
        plant.close()
