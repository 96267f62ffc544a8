"""Display units for plots and tables (the scenario and the FMUs stay in SI)."""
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
