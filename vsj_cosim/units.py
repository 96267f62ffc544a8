"""Display units for plots and tables (the scenario and the FMUs stay in SI). Beside the layers, like errors.py:
the scenario checks (system/) name the display units a plot may ask for, the outputs convert to them."""
from __future__ import annotations

import math

import numpy as np

# display unit -> (SI unit it converts from, factor)
DISPLAY_UNITS = {
    "deg": ("rad", 180.0 / math.pi),
    "deg/s": ("rad/s", 180.0 / math.pi),
    "mm": ("m", 1e3),
    "rpm": ("rad/s", 60.0 / (2.0 * math.pi)),
    "%": ("1", 100.0),
    "ms": ("s", 1e3),
}


def convert(values: np.ndarray, unit: str, display: str | None) -> tuple[np.ndarray, str]:
    """(values in display unit, label unit); a display unit that does not match `unit` is ignored."""
    if display is None or display not in DISPLAY_UNITS or DISPLAY_UNITS[display][0] != unit:
        return values, unit
    return values * DISPLAY_UNITS[display][1], display


def format_value(value: float | str, unit: str) -> str:
    """Human display of a metric value in SI `unit`: fractions as %, times in ms below 1 s."""
    if isinstance(value, str):
        return value
    if value != value:
        return "n/a"
    if unit == "1":
        return f"{100 * value:.3g} %"
    if unit == "s" and abs(value) < 1:
        return f"{1e3 * value:.4g} ms"
    return f"{value:.5g} {unit}".strip()
