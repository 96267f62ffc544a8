"""Metrics of a run: stiffness tracking error, step response, final value, value at a time.

Fractions (tracking errors, overshoot) are plain numbers (0.01 = 1 %); times are in s.
"""
from __future__ import annotations

import numpy as np

from ..master.observer import Observer
from ..master.run import Result
from ..result import MetricResult
from ..system.scenario import MetricSpec


def tracking(t: np.ndarray, y: np.ndarray, ref: np.ndarray, from_time: float) -> dict[str, float]:
    """mean, RMS and max of |y - ref| / |ref| over t >= from_time."""
    first = int(np.searchsorted(t, from_time - 1e-12))  # t rises: the samples from there on, as views
    e = np.abs(y[first:] - ref[first:]) / np.abs(ref[first:])
    return {"mean": float(np.mean(e)), "rms": float(np.sqrt(np.mean(e * e))), "max": float(np.max(e))}


def _crossing(t: np.ndarray, y: np.ndarray, level: float, start: int) -> float:
    """First time at or after index `start` where y reaches `level` (y rising), linearly interpolated."""
    above = np.nonzero(y[start:] >= level)[0]
    if not len(above):
        return float("nan")
    i = start + int(above[0])
    if i == 0 or y[i] == y[i - 1] or i == start:
        return float(t[i])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))


def step_response(t: np.ndarray, y: np.ndarray, ref: np.ndarray, band: float = 0.02, rise_low: float = 0.1,
                  rise_high: float = 0.9) -> dict[str, float]:
    """Overshoot, rise time (rise_low -> rise_high of the step), settling time (stays within band of the target).

    The step is where `ref` first changes; its size is ref(end) - y(step). Times are measured from the step.
    """
    changed = np.nonzero(np.abs(ref - ref[0]) > 1e-12 * max(1.0, abs(ref[0])))[0]
    if not len(changed):
        raise ValueError("the reference never steps")
    k = int(changed[0])
    t_step = float(t[k])
    y0, target = float(y[max(k - 1, 0)]), float(ref[-1])
    size = target - y0
    sign = 1.0 if size >= 0 else -1.0
    z = sign * (y - y0) / abs(size)           # normalized: 0 before, 1 at the target
    overshoot = max(0.0, float(np.max(z[k:])) - 1.0)
    rise = _crossing(t, z, rise_high, k) - _crossing(t, z, rise_low, k)
    outside = np.nonzero(np.abs(z[k:] - 1.0) > band)[0]
    if not len(outside):
        settling = 0.0
    elif outside[-1] + k == len(t) - 1:
        settling = float("nan")               # still outside the band at the end of the run
    else:
        i = k + int(outside[-1])
        # interpolate the last exit from the band between samples i and i + 1
        e0, e1 = abs(z[i] - 1.0), abs(z[i + 1] - 1.0)
        frac = (e0 - band) / (e0 - e1) if e0 != e1 else 1.0
        settling = float(t[i] + frac * (t[i + 1] - t[i]) - t_step)
    return {"overshoot": overshoot, "rise_time": rise, "settling_time": settling, "step_time": t_step,
            "step_size": size, "final_error": float(y[-1] - target)}


def evaluate(spec: MetricSpec, result: Result) -> MetricResult:
    t = result.time
    y = np.asarray(result.values[spec.signal], dtype=float)  # no copy of a float64 column
    unit = result.units.get(spec.signal, "")
    o = spec.options
    if spec.kind == "tracking":
        values = tracking(t, y, np.asarray(result.values[o["reference"]], dtype=float), float(o.get("from_time", t[0])))
        units = {k: "1" for k in values}
    elif spec.kind == "step":
        values = step_response(t, y, np.asarray(result.values[o["reference"]], dtype=float), float(o.get("band", 0.02)),
                               float(o.get("rise_low", 0.1)), float(o.get("rise_high", 0.9)))
        units = {"overshoot": "1", "rise_time": "s", "settling_time": "s", "step_time": "s", "step_size": unit,
                 "final_error": unit}
    elif spec.kind == "final_value":
        window = float(o.get("window", 0.0))
        mask = t >= t[-1] - window - 1e-12
        value = float(np.mean(y[mask]))
        values = {"value": value, "spread": float(np.max(y[mask]) - np.min(y[mask]))}
        units = {"value": unit, "spread": unit}
        if "target" in o:
            values["relative_error"] = abs(value - float(o["target"])) / abs(float(o["target"]))
            units["relative_error"] = "1"
    elif spec.kind == "value_at":
        values = {"value": float(np.interp(float(o["time"]), t, y))}
        units = {"value": unit}
    else:  # validated earlier
        raise ValueError(spec.kind)
    return MetricResult(spec.name, spec.kind, spec.signal, values, units, dict(spec.paper), spec.note,
                        dict(spec.bound))


def evaluate_all(specs: list[MetricSpec], result: Result) -> list[MetricResult]:
    out = []
    for spec in specs:
        try:
            out.append(evaluate(spec, result))
        except (ValueError, IndexError, ZeroDivisionError) as exc:
            out.append(MetricResult(spec.name, spec.kind, spec.signal, {}, {}, dict(spec.paper),
                                    f"not computed: {exc}", dict(spec.bound)))
    return out



def metrics_of_run(specs: list[MetricSpec], result: Result | None) -> list[MetricResult]:
    """The metrics of a run; none for a run that failed before its first step (one row, or no result)."""
    if result is None or len(result.time) <= 1:
        return []
    return evaluate_all(specs, result)


class MetricsObserver(Observer):
    """A scenario's metrics (its `[[metrics]]` specs, vsj_cosim.system.sections.MetricSpec) as an observer of
    the run: evaluated when it ends, then in `metrics` (the values `vsj-cosim run` writes to metrics.json)."""

    def __init__(self, specs: list[MetricSpec]):
        self.specs = list(specs)
        self.metrics: list[MetricResult] = []

    def run_ended(self, result: Result | None) -> None:
        self.metrics = metrics_of_run(self.specs, result)
