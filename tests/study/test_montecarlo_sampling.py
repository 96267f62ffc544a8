"""Sampling an [uncertainty] section (vsj_cosim.study.montecarlo): each distribution has the requested moments
within the sampling error of N draws, the same seed gives the same draws, and the bootstrap interval of the
mean covers the true mean as often as a 95 % interval should."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vsj_cosim.study.montecarlo import draw, from_uniforms, statistics, unit_uniforms
from vsj_cosim.system.uncertainty import Uncertain

N = 20_000
# Every bound below is Z standard errors of the estimate from N independent draws: a correct sampler fails
# one of these checks with probability about 6e-7 each (two-sided normal tail at 5 sigma).
Z = 5.0

SPECS = {
    "a.uniform": Uncertain("a.uniform", "uniform", 0.1, lo=0.06, hi=0.14),
    "a.normal": Uncertain("a.normal", "normal", 206e9, mean=206e9, std=2.06e9),
    "a.lognormal": Uncertain("a.lognormal", "lognormal", 3e-6, median=3e-6, sigma=math.log(2) / 2),
    "a.choice": Uncertain("a.choice", "choice", 1, values=(1, 2, 3), weights=(0.5, 0.3, 0.2)),
}


def check_mean_and_std(x: np.ndarray, mean: float, std: float, kurtosis: float) -> None:
    """Sample mean within Z std/sqrt(N); sample variance within Z se of s^2, se = std^2 sqrt((kurtosis - 1) / N)
    (the large-N standard error of a sample variance; kurtosis 3 for a normal, 1.8 for a uniform)."""
    assert abs(np.mean(x) - mean) < Z * std / math.sqrt(N)
    assert abs(np.var(x, ddof=1) - std ** 2) < Z * std ** 2 * math.sqrt((kurtosis - 1) / N)


def test_uniform_has_its_range_and_moments():
    spec = SPECS["a.uniform"]
    x = np.array(draw({spec.key: spec}, N, seed=11)[spec.key])
    assert spec.lo <= x.min() and x.max() <= spec.hi
    check_mean_and_std(x, 0.1, 0.08 / math.sqrt(12), kurtosis=1.8)


def test_normal_has_its_moments():
    spec = SPECS["a.normal"]
    x = np.array(draw({spec.key: spec}, N, seed=11)[spec.key])
    check_mean_and_std(x, spec.mean, spec.std, kurtosis=3.0)


def test_lognormal_is_normal_in_log_with_its_median():
    spec = SPECS["a.lognormal"]
    x = np.array(draw({spec.key: spec}, N, seed=11)[spec.key])
    assert x.min() > 0
    check_mean_and_std(np.log(x), math.log(spec.median), spec.sigma, kurtosis=3.0)
    # the closed-form mean median exp(sigma^2 / 2) that montecarlo.json's expectations use
    assert math.isclose(spec.expected_mean(), 3e-6 * math.exp(spec.sigma ** 2 / 2))


def test_choice_frequencies_follow_the_weights():
    spec = SPECS["a.choice"]
    x = draw({spec.key: spec}, N, seed=11)[spec.key]
    assert set(x) <= set(spec.values)
    for value, p in zip(spec.values, spec.weights):
        share = x.count(value) / N
        assert abs(share - p) < Z * math.sqrt(p * (1 - p) / N), (value, share)


def test_a_choice_with_a_zero_weight_never_draws_it():
    spec = Uncertain("a.c", "choice", 1, values=(1, 2, 3), weights=(0.5, 0.0, 0.5))
    assert 2 not in from_uniforms(spec, unit_uniforms(5, "a.c", 5000))


def test_uniforms_stay_inside_the_open_interval():
    u = unit_uniforms(0, "x.y", 100_000)
    assert 0.0 < u.min() and u.max() < 1.0


def test_same_seed_same_draws_and_streams_independent_of_each_other_and_of_n():
    a = draw(SPECS, 48, seed=3)
    assert a == draw(SPECS, 48, seed=3)
    assert a != draw(SPECS, 48, seed=4)
    # 24 samples are the first 24 of 48; a value's stream does not change when another is added or removed
    first = draw(SPECS, 24, seed=3)
    assert all(first[k] == a[k][:24] for k in SPECS)
    alone = draw({"a.normal": SPECS["a.normal"]}, 48, seed=3)
    assert alone["a.normal"] == a["a.normal"]
    # ... and the streams of different values are not the same stream
    assert not np.array_equal(unit_uniforms(3, "a.uniform", 8), unit_uniforms(3, "a.normal", 8))


def test_statistics_are_numpy_s():
    x = np.random.default_rng(1).normal(2.0, 0.5, 37)
    st = statistics(list(x) + [float("nan")], seed=0)  # a NaN (a metric not computed) is left out
    assert st["n"] == 37
    assert st["mean"] == float(np.mean(x)) and st["std"] == float(np.std(x, ddof=1))
    assert [st["p05"], st["p50"], st["p95"]] == [float(v) for v in np.percentile(x, [5, 50, 95])]
    assert st["ci95"][0] < st["mean"] < st["ci95"][1]
    assert statistics(list(x), seed=0) == {**st, "n": 37}  # seeded: the same interval again


def test_bootstrap_interval_covers_the_true_mean_95_percent_of_the_time():
    """Over 400 data sets of 30 normal values the percentile bootstrap interval of the mean must cover the true
    mean about 95 % of the time. For n = 30 its coverage is known to be somewhat below nominal (about 0.93-0.94:
    the interval is the normal one shrunk by sqrt((n-1)/n) and uses z instead of t); 400 trials have a binomial
    standard error of 0.012, so [0.89, 0.985] is that band widened by 3.5 standard errors."""
    rng = np.random.default_rng(2026)
    hits = 0
    trials = 400
    for k in range(trials):
        x = rng.normal(5.0, 2.0, 30)
        lo, hi = statistics(list(x), seed=k, resamples=1000)["ci95"]
        hits += lo <= 5.0 <= hi
    assert 0.89 <= hits / trials <= 0.985, hits / trials


@pytest.mark.parametrize("n", [0, 1])
def test_statistics_of_few_values(n):
    st = statistics([1.5] * n, seed=0)
    assert st["n"] == n
    if n == 0:
        assert st["mean"] is None and st["ci95"] == [None, None]
    else:
        assert st["mean"] == 1.5 and math.isnan(st["std"]) and st["ci95"] == [1.5, 1.5]
