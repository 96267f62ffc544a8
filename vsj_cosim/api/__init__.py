"""vsj_cosim as a library: load a scenario (a shipped one by name, a file, or one built in code), set values,
run it, get the results as numpy arrays with names and units, run a sweep, attach observers.
docs/api.md has the examples (they are run as tests: tests/api/test_api_doc.py).

    >>> import vsj_cosim
    >>> sim = vsj_cosim.load("paper_sine", {"experiment.stop_time": 0.5})
    >>> result = sim.run()
    >>> result["plant.K"], result.unit("plant.K")                       # doctest: +SKIP
"""
from __future__ import annotations

from ..errors import ScenarioError, SimulationError
from ..master.observer import Observer, RunStart
from ..output.observers import CsvFile, TimeSeries
from ..result import MetricResult, RunResult
from ..study.metrics import MetricsObserver
from .result_set import write_result_set
from .simulation import Simulation, SweepRun, from_dict, load

__all__ = ["CsvFile", "MetricResult", "MetricsObserver", "Observer", "RunResult", "RunStart", "ScenarioError",
           "Simulation", "SimulationError", "SweepRun", "TimeSeries", "from_dict", "load", "write_result_set"]
