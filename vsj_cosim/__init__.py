"""vsj_cosim: a generic fmpy-based FMI 2.0 co-simulation master, scenario files and the vsj-cosim CLI."""
from __future__ import annotations

from pathlib import Path

__version__ = "0.1.0"


def repo_root() -> Path:
    """The repository root (the package is installed editable from it): holds fmu_src/, build_fmu.py, scenarios/."""
    return Path(__file__).resolve().parents[1]
