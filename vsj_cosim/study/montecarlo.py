"""Monte Carlo over a scenario's [uncertainty] section: the seeded samples, one scenario per sample, and
the statistics of the metrics over the samples that ran to their end.

    samples = draw_samples(scenario, n=24, seed=3)   # [Sample]: values, the scenario to run (or why not)
    stats = statistics(values, seed=3)               # mean, std, p05, p50, p95, ci95 of the mean

Sampling: each uncertain value has its own stream of uniforms u in (0, 1), a PCG64 generator seeded by
numpy's SeedSequence(seed, spawn_key=(crc32 of "inst.var",)), turned into the distribution by its inverse
CDF (normal: scipy.special.ndtri). So the same seed gives the same samples on any machine (PCG64's raw
stream and the conversion to doubles are fixed by numpy; the inverse CDF is plain double arithmetic),
sample k does not depend on how many samples are drawn (24 samples are the first 24 of 48), and adding
or removing one uncertain value leaves the others' samples as they were.

Statistics (numpy): mean; std with ddof = 1 (the sample standard deviation); p05, p50, p95 by numpy's
default percentile (linear interpolation between order statistics); ci95 the 95 % percentile bootstrap
interval of the mean from BOOTSTRAP_RESAMPLES resamples drawn with a generator seeded by (seed, "bootstrap").
A value that could not be computed (NaN) is left out of its metric's statistics; `n` says how many entered.
"""
from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import ScenarioError
from ..system.checks import Value, check_value
from ..system.scenario import Scenario
from ..system.uncertainty import Uncertain

BOOTSTRAP_RESAMPLES = 2000
_BOOTSTRAP_KEY = zlib.crc32(b"bootstrap")


@dataclass
class Sample:
    index: int                     # 0-based
    label: str                     # "sample_07": also its sub-folder
    values: dict[str, Value]       # "inst.var" -> the sampled value
    scenario: Scenario | None      # None when a value was refused (error says why)
    error: str = ""


def unit_uniforms(seed: int, key: str, n: int) -> np.ndarray:
    """n uniforms in the open interval (0, 1) from the stream of `key` (its crc32 keys the stream)."""
    seq = np.random.SeedSequence(entropy=int(seed), spawn_key=(zlib.crc32(key.encode("utf-8")),))
    u = np.random.Generator(np.random.PCG64(seq)).random(n)  # k / 2^53, k in [0, 2^53)
    return u + 2.0 ** -54  # the middle of each of the 2^53 cells: never 0, never 1 (inverse CDFs stay finite)


def from_uniforms(spec: Uncertain, u: np.ndarray) -> list[Value]:
    """The distribution's values at the uniforms u (its inverse CDF)."""
    if spec.dist == "uniform":
        return [float(x) for x in spec.lo + (spec.hi - spec.lo) * u]
    if spec.dist in ("normal", "lognormal"):
        from scipy.special import ndtri  # noqa: PLC0415 - scipy loads only when sampling

        z = ndtri(u)
        with np.errstate(over="ignore"):  # a draw beyond a double is inf, and its sample is refused as out of range
            x = spec.mean + spec.std * z if spec.dist == "normal" else spec.median * np.exp(spec.sigma * z)
        return [float(v) for v in x]
    edges = np.cumsum(spec.weights)
    edges[-1] = 1.0  # the weights sum to 1 up to rounding: every u falls in some value's cell
    return [spec.values[int(i)] for i in np.searchsorted(edges, u, side="right")]


def draw(uncertainty: dict[str, Uncertain], n: int, seed: int) -> dict[str, list[Value]]:
    """"inst.var" -> its n sampled values."""
    return {key: from_uniforms(spec, unit_uniforms(seed, key, n)) for key, spec in uncertainty.items()}


def draw_samples(sc: Scenario, n: int, seed: int) -> list[Sample]:
    """n samples of the scenario's [uncertainty], each with the scenario to run: the nominal scenario with the
    sampled values set and the section removed. A value outside its variable's range (a draw in the far tail
    of a normal) is not run: the sample carries the reason instead."""
    if not sc.study.uncertainty:
        raise ScenarioError(sc.path, "uncertainty", "--monte-carlo needs an [uncertainty] section in the scenario "
                            "(docs/scenarios.md)")
    drawn = draw(sc.study.uncertainty, n, seed)
    width = len(str(n))
    out = []
    for i in range(n):
        values = {key: drawn[key][i] for key in sc.study.uncertainty}
        label = f"sample_{i + 1:0{width}d}"
        try:
            for key, value in values.items():
                inst, var = key.split(".", 1)
                check_value(sc.system.variables[inst][var], value, sc.path, f"uncertainty.{key} (sample {i + 1})")
        except ScenarioError as exc:
            out.append(Sample(i, label, values, None, f"not run: {exc}"))
            continue
        out.append(Sample(i, label, values, sample_scenario(sc, values, i, n, seed)))
    return out


def sample_scenario(sc: Scenario, values: dict[str, Value], index: int, n: int, seed: int) -> Scenario:
    """The scenario of one sample (a copy: the loaded scenario stays as it is)."""
    instances = sc.system.copied_instances()
    for key, value in values.items():
        inst, var = key.split(".", 1)
        instances[inst].parameters[var] = value
    shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
    notes = list(sc.study.notes) + [f"Monte Carlo sample {index + 1} of {n} (seed {seed}) of the [uncertainty] "
                                    f"of {sc.name}: {shown}."]
    return sc.with_system(instances=instances).with_study(uncertainty={}, notes=notes)


def statistics(values: Sequence[float], seed: int, resamples: int = BOOTSTRAP_RESAMPLES) -> dict:
    """mean, std (ddof 1), p05, p50, p95 and ci95 (bootstrap of the mean) of the finite values; n of them."""
    x = np.asarray([float(v) for v in values], dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "p05": None, "p50": None, "p95": None, "ci95": [None, None]}
    p05, p50, p95 = (float(v) for v in np.percentile(x, [5.0, 50.0, 95.0]))
    seq = np.random.SeedSequence(entropy=int(seed), spawn_key=(_BOOTSTRAP_KEY,))
    picks = np.random.Generator(np.random.PCG64(seq)).integers(0, n, size=(resamples, n))
    means = x[picks].mean(axis=1)
    lo, hi = (float(v) for v in np.percentile(means, [2.5, 97.5]))
    return {"n": n, "mean": float(np.mean(x)), "std": float(np.std(x, ddof=1)) if n > 1 else math.nan,
            "p05": p05, "p50": p50, "p95": p95, "ci95": [lo, hi]}


METHOD = {
    "sampling": "per uncertain value a PCG64 stream seeded by SeedSequence(seed, spawn_key=(crc32(key),)); "
                "uniforms mapped by the inverse CDF",
    "std": "sample standard deviation (ddof = 1)",
    "percentiles": "numpy.percentile, linear interpolation between order statistics",
    "ci95": f"95 % percentile bootstrap interval of the mean, {BOOTSTRAP_RESAMPLES} resamples, seeded by "
            "SeedSequence(seed, spawn_key=(crc32('bootstrap'),))",
    "excluded": "failed samples, and metric values that could not be computed (NaN)",
}
