"""vsj_cosim: a generic fmpy-based FMI 2.0 co-simulation master, scenario files and the vsj-cosim CLI."""
from __future__ import annotations

__version__ = "0.1.0"
