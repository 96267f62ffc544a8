"""VSJSignal: the four modes, the random mode against an independent re-implementation of its
specification (docs/signal.md), its statistics over a long run, seeds, and step-size independence."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmu_helpers import Slave, fmpy_compiled_copy, unzip

TS = 1e-3


def open_signal(signal_dir: str, start: float = 0.0, **params: float | int) -> Slave:
    """One initialized VSJSignal instance; its output is get("y")."""
    sig = Slave(signal_dir, "signal")
    sig.initialize(start, **params)
    return sig


def record(signal_dir: str, h: float, n: int, start: float = 0.0,
           **params: float | int) -> tuple[np.ndarray, np.ndarray]:
    """y at start and after each of n steps of size h; times t_i = start + i h as the FMU computes them."""
    sig = open_signal(signal_dir, start=start, **params)
    times, ys = [start], [sig.get("y")]
    for i in range(n):
        t = start + i * h
        sig.fmu.doStep(t, h)
        times.append(t + h)
        ys.append(sig.get("y"))
    sig.close()
    return np.array(times), np.array(ys)


# ---------------------------------------------------------------- independent reference of docs/signal.md

MASK64 = (1 << 64) - 1


class Splitmix64:
    def __init__(self, seed: int) -> None:
        self.state = seed & MASK64  # the Integer seed as a two's-complement 64-bit value

    def next(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def normal(self) -> float:
        g = 0.0
        for _ in range(12):
            g += (float(self.next() >> 11) + 0.5) * 2.0 ** -53
        return g - 6.0


def reference_samples(seed: int, bandwidth: float, ts: float, n: int) -> np.ndarray:
    """Unit-variance samples X_0..X_{n-1} exactly as docs/signal.md specifies them (same operation order)."""
    x = 2.0 * math.pi * (bandwidth / math.sqrt(math.sqrt(2.0) - 1.0)) * ts
    a = 1.0
    for k in range(17, 0, -1):
        a = 1.0 - x * a / k
    b = (1.0 - a * a) / math.sqrt(1.0 + a * a)
    s1 = math.sqrt(1.0 - a * a)
    c = a / math.sqrt(1.0 + a * a)
    rng = Splitmix64(seed)
    x1 = rng.normal()
    big_x = c * x1 + math.sqrt(1.0 - c * c) * rng.normal()
    out = np.empty(n)
    for k in range(n):
        out[k] = big_x
        big_x, x1 = a * big_x + b * x1, a * x1 + s1 * rng.normal()
    return out


def reference_value(samples: np.ndarray, t: float, start: float, ts: float, mean: float, variance: float) -> float:
    r = (t - start) / ts
    k = math.floor(r)
    frac = r - k
    if frac > 1.0 - 1e-6:
        k, frac = k + 1, 0.0
    elif frac < 1e-6:
        frac = 0.0
    return mean + math.sqrt(variance) * (samples[k] + frac * (samples[k + 1] - samples[k]))


def autocorrelation(n: np.ndarray | int, a: float) -> np.ndarray:
    """rho[n] of the double-pole AR filter: a^n (1 + n (1 - a^2)/(1 + a^2)) (derivation in docs/signal.md)."""
    n = np.abs(np.asarray(n, dtype=float))
    return a ** n * (1.0 + n * (1.0 - a * a) / (1.0 + a * a))


RANDOM_K = dict(mode=4, mean=2000.0, variance=1e4, bandwidth=2.0, seed=1, Ts=TS)  # paper's random K_ref
DIST = dict(mode=4, mean=0.0, variance=0.005 ** 2, bandwidth=10.0, seed=7, Ts=TS)  # R_e, docs/signal.md


# ---------------------------------------------------------------- FMU packaging

def test_validates(signal_fmu: Path) -> None:
    assert validate_fmu(str(signal_fmu)) == []


@pytest.mark.slow
def test_rebuilds_from_sources_with_fmpy_compile(signal_fmu: Path, signal_dir: str, tmp_path: Path) -> None:
    rebuilt = unzip(fmpy_compiled_copy(signal_fmu, tmp_path), tmp_path / "unzipped")
    for params in (RANDOM_K, dict(mode=3, offset=2000.0, amplitude=1000.0, frequency=1.0)):
        _, y_ours = record(signal_dir, 0.01, 100, **params)
        _, y_cmake = record(rebuilt, 0.01, 100, **params)
        np.testing.assert_array_equal(y_cmake, y_ours)


# ---------------------------------------------------------------- deterministic modes

def test_constant_mode(signal_dir: str) -> None:
    _, y = record(signal_dir, 0.1, 10, mode=1, offset=0.64)
    assert np.all(y == 0.64)


def test_step_mode_switches_at_step_time(signal_dir: str) -> None:
    t, y = record(signal_dir, 1e-3, 300, mode=2, offset=2.356, stepHeight=0.1745, stepTime=0.1)
    # t = 100 * 1e-3 accumulates rounding; within 1e-9 s it is the step instant and y has stepped.
    assert np.all(y[t < 0.1 - 1e-6] == 2.356)
    assert np.all(y[t > 0.1 - 1e-6] == 2.356 + 0.1745)
    assert y[100] == 2.356 + 0.1745


def test_sine_mode_is_the_paper_reference(signal_dir: str) -> None:
    t, y = record(signal_dir, 1e-3, 2000, mode=3, offset=2000.0, amplitude=1000.0, frequency=1.0)
    np.testing.assert_allclose(y, 1000.0 * np.sin(2.0 * np.pi * t) + 2000.0, rtol=0, atol=1e-9)
    t, y = record(signal_dir, 0.013, 50, mode=3, offset=-1.0, amplitude=0.5, frequency=3.0, phase=0.7)
    np.testing.assert_allclose(y, -1.0 + 0.5 * np.sin(2.0 * np.pi * 3.0 * t + 0.7), rtol=0, atol=1e-12)


# ---------------------------------------------------------------- the random mode

def test_random_matches_the_specification_bit_for_bit(signal_dir: str) -> None:
    """The documented algorithm, re-implemented here in Python, reproduces the FMU exactly."""
    for start, h in ((0.0, TS), (0.5, 3.7e-4)):
        n = 1500
        t, y = record(signal_dir, h, n, start=start, **RANDOM_K)
        samples = reference_samples(1, 2.0, TS, int(n * h / TS) + 3)
        expected = [reference_value(samples, ti, start, TS, 2000.0, 1e4) for ti in t]
        np.testing.assert_array_equal(y, expected)


def test_random_same_seed_identical_different_seed_different(signal_dir: str) -> None:
    _, y1 = record(signal_dir, 0.01, 500, **RANDOM_K)
    _, y1b = record(signal_dir, 0.01, 500, **RANDOM_K)
    _, y2 = record(signal_dir, 0.01, 500, **{**RANDOM_K, "seed": 2})
    _, y3 = record(signal_dir, 0.01, 500, **{**RANDOM_K, "seed": -1})
    np.testing.assert_array_equal(y1, y1b)
    for other in (y2, y3):
        assert np.max(np.abs(other - y1)) > 50.0  # half a standard deviation at least somewhere
        assert abs(np.corrcoef(y1, other)[0, 1]) < 0.3  # 5 s of a 2 Hz signal: ~20 independent values


def test_random_is_independent_of_the_communication_step(signal_dir: str) -> None:
    n = 2000
    t_ref, y_ref = record(signal_dir, TS, n, **RANDOM_K)
    for h, every in ((TS / 4, 4), (5 * TS, 1)):
        t, y = record(signal_dir, h, n * 4 if every == 4 else n // 5, **RANDOM_K)
        if every == 4:
            np.testing.assert_array_equal(y[::4], y_ref)
        else:
            np.testing.assert_array_equal(y, y_ref[::5])
    # A step that never lands on the sample grid still sees the same continuous signal.
    t, y = record(signal_dir, 0.77 * TS, 2000, **RANDOM_K)
    np.testing.assert_allclose(y, np.interp(t, t_ref, y_ref), rtol=0, atol=1e-9)


def test_random_long_run_mean_variance_and_correlation(signal_dir: str) -> None:
    """4000 s read every 0.25 s (n = 16000). The bounds are 4.5 standard errors of each estimator,
    computed from the process's autocorrelation (not from the n alone), so a correct generator
    fails with probability < 1e-4 while a 1.5 % bias in the variance or mean drift of 2 would fail."""
    mean, var, bw, dt, n = 2000.0, 1e4, 2.0, 0.25, 16000
    _, y = record(signal_dir, dt, n, **{**RANDOM_K, "seed": 12345})
    y = y[1:]
    a = math.exp(-2.0 * math.pi * bw / math.sqrt(math.sqrt(2.0) - 1.0) * TS)
    lags = np.arange(1, n)
    rho = autocorrelation(lags * round(dt / TS), a)
    weights = 1.0 - lags / n
    se_mean = math.sqrt(var / n * (1.0 + 2.0 * np.sum(weights * rho)))
    se_var = var * math.sqrt(2.0 / n * (1.0 + 2.0 * np.sum(weights * rho ** 2)))  # Gaussian fourth moment
    assert abs(y.mean() - mean) < 4.5 * se_mean, (y.mean(), se_mean)
    assert abs(y.var(ddof=1) - var) < 4.5 * se_var, (y.var(ddof=1), se_var)
    # Correlation at a lag of 0.1 s (about one correlation time), from 200 s read every 10 ms.
    _, z = record(signal_dir, 10 * TS, 20000, **{**RANDOM_K, "seed": 99})
    z = (z - mean) / math.sqrt(var)
    r_hat = np.mean(z[:-10] * z[10:])
    r_exp = float(autocorrelation(100, a))
    # 200 s, about 400 correlation times: the estimator's standard error is ~0.05.
    assert abs(r_hat - r_exp) < 0.2, (r_hat, r_exp)


@pytest.mark.slow
def test_random_is_stationary_from_the_start(signal_dir: str) -> None:
    """Across seeds, y(t0) already has the full variance (the filter starts in its stationary law)."""
    y0 = []
    for seed in range(400):
        sig = open_signal(signal_dir, seed=seed, mode=4, mean=0.0, variance=1.0, bandwidth=2.0)
        y0.append(sig.get("y"))
        sig.close()
    y0 = np.array(y0)
    # chi-square with 399 degrees of freedom: 4.5 sigma is +-0.32 of the variance
    assert abs(y0.var(ddof=1) - 1.0) < 0.32
    assert abs(y0.mean()) < 4.5 / math.sqrt(400)


def test_paper_disturbance_stays_well_under_the_motor_rating(signal_dir: str) -> None:
    _, y = record(signal_dir, TS, 20000, **DIST)
    assert abs(np.std(y) - 0.005) < 0.0015
    assert np.max(np.abs(y)) < 0.1 * 0.2 * 1.5  # peaks about 4 sigma = 10 % of the rated 0.2 N.m


def test_too_coarse_sampling_is_refused_with_a_clear_message(signal_dir: str) -> None:
    sig = Slave(signal_dir, "s")
    sig.enter_initialization(0.0, mode=4, bandwidth=20.0)
    with pytest.raises(FMICallException):
        sig.fmu.exitInitializationMode()
    messages = [m.message for m in sig.messages]
    assert any("bandwidth * Ts" in m and "decrease Ts" in m for m in messages), messages
    sig.fmu.freeInstance()
