"""Metrics against closed forms: tracking errors, second-order step response, final values."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vsj_cosim.study.metrics import step_response, tracking
from vsj_cosim.units import format_value as fmt


def test_tracking_error_of_a_known_offset():
    t = np.linspace(0, 2, 2001)
    ref = 1000 * np.sin(2 * np.pi * t) + 2000
    y = ref * (1 + 0.01 * np.sign(np.sin(7 * t) + 1e-9))      # |e| / ref = 1 % everywhere
    m = tracking(t, y, ref, 0.0)
    assert m["mean"] == pytest.approx(0.01, rel=1e-9) and m["max"] == pytest.approx(0.01, rel=1e-9)
    y2 = ref + 0.02 * ref * (t > 1.0)                          # 2 % on the second half only
    m2 = tracking(t, y2, ref, 0.0)
    assert m2["rms"] == pytest.approx(0.02 * math.sqrt(1000 / 2001), rel=1e-9)
    assert tracking(t, y2, ref, 1.0005)["mean"] == pytest.approx(0.02)


def test_second_order_step_response_matches_closed_forms():
    zeta, wn, t0, size = 0.6, 60.0, 0.1, 0.2
    t = np.arange(0, 1.0 + 1e-12, 1e-5)
    tau = np.clip(t - t0, 0, None)
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    y = 1.0 + size * (1 - np.exp(-zeta * wn * tau) * np.sin(wd * tau + phi) / math.sqrt(1 - zeta**2))
    ref = 1.0 + size * (t >= t0)
    m = step_response(t, y, ref)
    assert m["overshoot"] == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-4)
    assert m["step_time"] == pytest.approx(t0)
    # rise time 10-90 % and 2 % settling, by root finding on the closed form
    from scipy.optimize import brentq
    z = lambda s: 1 - math.exp(-zeta * wn * s) * math.sin(wd * s + phi) / math.sqrt(1 - zeta**2)  # noqa: E731
    t10, t90 = brentq(lambda s: z(s) - 0.1, 0, 0.05), brentq(lambda s: z(s) - 0.9, 0, 0.05)
    assert m["rise_time"] == pytest.approx(t90 - t10, rel=1e-4)
    s = np.arange(0, 0.9, 1e-6)
    e = np.abs(1 - np.exp(-zeta * wn * s) * np.sin(wd * s + phi) / math.sqrt(1 - zeta**2) - 1)
    assert m["settling_time"] == pytest.approx(s[np.nonzero(e > 0.02)[0][-1]], abs=2e-5)


def test_step_response_down_and_unsettled():
    t = np.linspace(0, 1, 1001)
    ref = np.where(t >= 0.2, -1.0, 0.0)
    y = np.where(t >= 0.2, -(1 - np.exp(-(t - 0.2) / 0.05)), 0.0)
    m = step_response(t, y, ref)
    assert m["overshoot"] == 0.0
    assert m["rise_time"] == pytest.approx(0.05 * math.log(9), rel=2e-2)
    assert m["settling_time"] == pytest.approx(0.05 * math.log(50), rel=2e-2)
    slow = np.where(t >= 0.2, -(1 - np.exp(-(t - 0.2) / 5.0)), 0.0)
    assert math.isnan(step_response(t, slow, ref)["settling_time"])


def test_display_format():
    assert fmt(0.103, "1") == "10.3 %" and fmt(0.0299, "s") == "29.9 ms" and fmt(1.5856, "rad/s") == "1.5856 rad/s"
    assert fmt("< 5 %", "1") == "< 5 %" and fmt(float("nan"), "s") == "n/a"
