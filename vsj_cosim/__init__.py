"""vsj_cosim: a generic fmpy-based FMI co-simulation master, scenario files and the vsj-cosim CLI.

The Python API (vsj_cosim.api, docs/api.md) is re-exported here on first use -- vsj_cosim.load("paper_sine")
-- so that importing the package (as `vsj-cosim --help` does) loads none of the simulation code."""
from __future__ import annotations

__version__ = "0.1.0"

_API = ("CsvFile", "MetricResult", "MetricsObserver", "Observer", "RunResult", "RunStart", "ScenarioError",
        "Simulation", "SimulationError", "SweepRun", "TimeSeries", "from_dict", "load", "write_result_set")


def __getattr__(name: str):
    if name in _API:
        from . import api  # noqa: PLC0415 - on first use

        return getattr(api, name)
    raise AttributeError(f"module 'vsj_cosim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
