"""Static design analysis: crank synthesis against the paper, the FMU-read curves against a Python oracle."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vsj_cosim.vsj.design import DEG, characteristic_curves, crank_synthesis, transmission_angle

E, D_T, L, D, L0, L1, L2, L3, F = 206e9, 3e-3, 51e-3, 8e-3, 5e-3, 14e-3, 34e-3, 12e-3, 0.1
C = 3 * E * math.pi * D_T**4 * (L + D / 2) ** 2 / 8


def l_oracle(theta):  # Eqs. 23-27
    l4 = L1 * np.sin(theta) + L2 * np.cos(np.arcsin((L3 - L1 * np.cos(theta)) / L2))
    return L + D / 2 - L0 - l4


def k_oracle(l, psi=0.0):  # Eq. 22, corrected denominator
    return C / (l**3 + 3 * L * l**2) * np.cos(psi)


def tf_oracle(T, l):  # Eqs. 28-29
    return T * (2 * L + l) / (2 * (L + D / 2) * (L - l)) * F * L3


def test_crank_synthesis_reproduces_eqs_1_to_4():
    s = crank_synthesis(20.0, 30.0)
    assert s.R_c == pytest.approx(43.86, abs=0.005)
    assert s.cos_beta == pytest.approx(0.9169, abs=5e-5)
    assert (s.L1, s.L2, s.L3) == (pytest.approx(13.96, abs=0.01), pytest.approx(34.47, abs=0.005),
                                  pytest.approx(11.32, abs=0.005))
    assert s.gamma_min_deg == pytest.approx(42.81, abs=0.005)
    assert transmission_angle(14, 34, 12) == pytest.approx(40.12, abs=0.005)


@pytest.fixture(scope="module")
def curves(plant_fmu):
    return characteristic_curves(plant_fmu, theta_deg=np.array([120.0, 130.0, 150.0, 170.0, 190.0]))


def test_curves_read_from_the_fmu_match_the_equations(curves):
    th = curves["theta_deg"] * DEG
    np.testing.assert_allclose(curves["l"], l_oracle(th), rtol=1e-9)
    np.testing.assert_allclose(curves["K0"], k_oracle(l_oracle(th)), rtol=1e-9)
    np.testing.assert_allclose(curves["K0"], [3901.1, 2286.2, 953.3, 516.2, 354.1], atol=0.06)
    psi = curves["fig10"]["psi_deg"] * DEG
    np.testing.assert_allclose(curves["fig10"]["K"], k_oracle(l_oracle(th))[:, None] * np.cos(psi)[None, :],
                               rtol=1e-9)
    # Fig. 9 inverts T = K0 sin(psi) (Eq. 20) on a grid: within the grid's interpolation error
    T = curves["fig9"]["torque"]
    expect = np.arcsin(T[None, :] / k_oracle(l_oracle(th))[:, None])
    np.testing.assert_allclose(curves["fig9"]["psi"], expect, atol=2e-5)
    # Fig. 12 at T = 20 N.m
    np.testing.assert_allclose(curves["fig12"]["tau_J"], 20.0, rtol=1e-5)
    np.testing.assert_allclose(curves["fig12"]["tau_f"], tf_oracle(20.0, l_oracle(th)), rtol=1e-4)


def test_paper_bounds_and_the_documented_discrepancies(curves):
    r = curves["range"]
    assert r["K_at_l_9.6mm"] == pytest.approx(3968.2, abs=0.2)      # the paper's 3968 at l = 9.6 mm
    assert r["theta_at_K_368"] == pytest.approx(187.3, abs=0.05)     # the paper's 368 is not at 190 deg
    assert r["psi_max_at_25Nm_deg"] == pytest.approx(math.degrees(math.asin(25 / k_oracle(l_oracle(190 * DEG)))),
                                                     abs=1e-3)
    assert r["psi_max_at_25Nm_deg"] < 8.0
    # Fig. 8 starts where the FMU accepts the crank range and rises monotonically from there
    assert np.all(np.diff(curves["fig8"]["l"]) > 0)
    np.testing.assert_allclose(curves["fig8"]["l"], l_oracle(curves["fig8"]["theta_deg"] * DEG), rtol=1e-9)


def test_fig8_spans_0_to_190_deg_and_agrees_with_the_fmu_where_both_exist(curves):
    f8 = curves["fig8"]
    kin_theta, kin_l = f8["theta_deg_kinematics"], f8["l_kinematics"]
    assert kin_theta[0] == 0.0 and kin_theta[-1] == 190.0 and np.all(np.isfinite(kin_l))
    np.testing.assert_allclose(kin_l, l_oracle(kin_theta * DEG), rtol=1e-12)
    # the FMU's points lie on the kinematic curve
    np.testing.assert_allclose(np.interp(f8["theta_deg"], kin_theta, kin_l), f8["l"], rtol=1e-9)
    # below the FMU's branch l falls with theta_R: the FMU only evaluates where l rises
    assert f8["theta_deg"][0] > 30 and kin_l[0] > kin_l[int(f8["theta_deg"][0]) - 5]
