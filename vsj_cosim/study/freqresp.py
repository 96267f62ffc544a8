"""Stepped-sine frequency response by co-simulation (`vsj-cosim freqresp`).

For every amplitude A and frequency f, one run of the scenario in which the input u (its connection
replaced: vsj_cosim.study.driven) follows

    u(t) = offset + A sin(2 pi f (t - start_time))

(the value set before step k is u(t_k)), long enough for the transient and then `periods` whole periods.
Over the last `periods` periods (the nearest whole number of communication steps), each output y is fitted by
linear least squares to y ~ c + sum_h (a_h sin(h w t) + b_h cos(h w t)), h = 1 .. H (H up to 5 harmonics,
below the Nyquist frequency 1 / (2 step)); the harmonics in the fit keep the first one's estimate unbiased
by the others on a window that is not exactly whole periods of the grid. Then

    gain = |a_1 + j b_1| / A,   phase = atan2(b_1, a_1)  (y_1 = |Y_1| sin(w t + phase); unwrapped over f),
    thd  = sqrt(sum_{h >= 2} (a_h^2 + b_h^2)) / |Y_1|   (of the harmonics in the fit).

Bandwidth (per output and amplitude): the frequency at which the gain first falls below 1 / sqrt(2) of the
gain at the lowest frequency (-3 dB), interpolated linearly in (log f, dB) between the bracketing points;
None when the gain stays above it over the range.

The points are independent runs: they go on a process pool (vsj_cosim.study.forked_pool) as a sweep's
combinations do, each worker resetting its FMU instances between points.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import SimulationError
from ..fmi.instance_cache import InstanceCache
from ..master.run import run_scenario
from ..system.scenario import Scenario
from .driven import drive

MAX_HARMONICS = 5
MINUS_3DB = 1.0 / math.sqrt(2.0)


@dataclass(frozen=True)
class Point:
    amplitude: float
    frequency: float


@dataclass
class PointResult:
    point: Point
    gains: dict[str, float] = field(default_factory=dict)       # output -> gain
    phases: dict[str, float] = field(default_factory=dict)      # output -> phase [rad], not unwrapped
    thd: dict[str, float] = field(default_factory=dict)
    means: dict[str, float] = field(default_factory=dict)       # output -> the fitted constant c
    stop_time: float = 0.0
    window: tuple[float, float] = (0.0, 0.0)                    # analysed [t0, t1] (s)
    harmonics: int = 0
    seconds: float = 0.0
    error: str = ""


def frequencies(lo: float, hi: float, n: int, log: bool) -> list[float]:
    if n == 1:
        return [lo]
    return [float(v) for v in (np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n))]


def first_harmonic(t: np.ndarray, y: np.ndarray, f: float, harmonics: int) -> tuple[float, complex, float]:
    """(constant, a_1 + j b_1, thd) of the least-squares fit of y(t) described in the module docstring."""
    w = 2.0 * math.pi * f
    cols = [np.ones_like(t)]
    for h in range(1, harmonics + 1):
        cols += [np.sin(h * w * t), np.cos(h * w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    y1 = complex(coef[1], coef[2])
    higher = math.sqrt(sum(float(coef[2 * h - 1]) ** 2 + float(coef[2 * h]) ** 2 for h in range(2, harmonics + 1)))
    return float(coef[0]), y1, (higher / abs(y1) if abs(y1) > 0 else math.nan)


@dataclass
class FreqrespProblem:
    """Plain data: the scenario, the driven input, the outputs, the sine's offset and the timing."""
    scenario: Scenario
    input: str
    outputs: list[str]
    offset: float
    periods: int = 5
    settle: float = 0.5        # s of transient at least (and at least one period)
    engine: str = "c"
    notes: list[str] = field(default_factory=list)

    def timing(self, f: float) -> tuple[int, int]:
        """(steps in the run, steps in the analysed window) for frequency f."""
        h = self.scenario.experiment.step
        window = max(1, int(round(self.periods / (f * h))))
        settle = int(math.ceil(max(self.settle, 1.0 / f) / h - 1e-9))
        return settle + window, window

    def harmonics(self, f: float) -> int:
        nyquist = 0.5 / self.scenario.experiment.step
        return max(1, min(MAX_HARMONICS, int(math.floor(nyquist / f * (1.0 - 1e-9)))))

    def scenario_for(self, pt: Point) -> Scenario:
        steps, _window = self.timing(pt.frequency)
        exp = self.scenario.experiment
        sc = self.scenario.with_experiment(stop_time=exp.start_time + steps * exp.step,
                                           record=list(dict.fromkeys(self.outputs)), record_interval=None)
        t = sc.experiment.start_time + np.arange(steps + 1) * sc.experiment.step
        u = self.offset + pt.amplitude * np.sin(2.0 * math.pi * pt.frequency * (t - sc.experiment.start_time))
        driven, _notes = drive(sc, {self.input: (t, u)}, option="--input")
        return driven

    def failed(self, pt: Point, reason: str) -> PointResult:
        """The point's result when its worker process died running it (vsj_cosim.study.forked_pool)."""
        return PointResult(pt, error=reason)

    def evaluate(self, pt: Point, instances: InstanceCache | None = None) -> PointResult:
        started = time.perf_counter()
        out = PointResult(pt)
        try:
            sc = self.scenario_for(pt)
            out.stop_time = sc.experiment.stop_time
            result = run_scenario(sc, log=lambda _m: None, engine=self.engine,
                                  instances=instances if sc.options.reuse_instances else None)
            if not result.complete:
                raise SimulationError(f"the run ended early ({result.status}) at t = {result.status_time}")
        except SimulationError as exc:
            out.error, out.seconds = str(exc), time.perf_counter() - started
            return out
        except Exception as exc:  # e.g. an FMU that refuses the values at instantiation
            out.error, out.seconds = f"{type(exc).__name__}: {exc}", time.perf_counter() - started
            return out
        _steps, window = self.timing(pt.frequency)
        t = result.time[-window:] - sc.experiment.start_time
        out.window = (float(result.time[-window]), float(result.time[-1]))
        out.harmonics = self.harmonics(pt.frequency)
        for key in self.outputs:
            c, y1, thd = first_harmonic(t, np.asarray(result.values[key][-window:], dtype=np.float64),
                                        pt.frequency, out.harmonics)
            out.gains[key] = abs(y1) / pt.amplitude
            out.phases[key] = math.atan2(y1.imag, y1.real)
            out.thd[key] = thd
            out.means[key] = c
        out.seconds = time.perf_counter() - started
        return out


def unwrapped_phases_deg(results: list[PointResult], output: str) -> dict[Point, float]:
    """Phase in degrees per point, unwrapped along frequency for each amplitude (starting near 0)."""
    out: dict[Point, float] = {}
    for a in sorted({r.point.amplitude for r in results}):
        row = sorted((r for r in results if r.point.amplitude == a and not r.error), key=lambda r: r.point.frequency)
        if not row:
            continue
        ph = np.unwrap([r.phases[output] for r in row])
        ph -= 2.0 * math.pi * round(ph[0] / (2.0 * math.pi))
        out.update({r.point: float(math.degrees(p)) for r, p in zip(row, ph)})
    return out


def bandwidth(freqs: list[float], gains: list[float]) -> float | None:
    """-3 dB frequency relative to the gain at the lowest frequency (module docstring)."""
    pairs = sorted(zip(freqs, gains))
    ref = pairs[0][1]
    if not ref > 0:
        return None
    level = 20.0 * math.log10(MINUS_3DB)
    prev = None
    for f, g in pairs:
        db = 20.0 * math.log10(g / ref) if g > 0 else -math.inf
        if db < level:
            if prev is None or not math.isfinite(db):
                return f
            f0, db0 = prev
            frac = (level - db0) / (db - db0)
            return float(math.exp(math.log(f0) + frac * (math.log(f) - math.log(f0))))
        prev = (f, db)
    return None
