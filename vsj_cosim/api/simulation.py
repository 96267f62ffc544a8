"""A scenario to run from Python: set values, run (results as numpy arrays with names and units), run a sweep,
attach observers. docs/api.md has the examples."""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterable, Mapping, Sequence

import tomli_w

from ..errors import ScenarioError
from ..result import MetricResult, RunResult
from .loading import load_source, load_table

if TYPE_CHECKING:
    from ..master.observer import Observer
    from ..system.scenario import Scenario


def load(scenario: str | Path, values: Mapping[str, object] | None = None, *, inputs: Path | str | None = None,
         allow_large: bool = False, quiet: bool = True) -> "Simulation":
    """A shipped scenario by name ("paper_sine"), or a .toml, .ssp or .fmu file, with `values` set
    ({"plant.tau_L": 1.5, "experiment.stop_time": 2.0}, as `vsj-cosim run --set`). Raises ScenarioError
    naming the file and key. inputs: an input table (CSV) for a single .fmu. allow_large: lift the size limits
    (docs/reliability.md). quiet: no progress bar while our FMUs are built."""
    text = str(scenario)
    inputs = Path(inputs) if inputs is not None else None
    return Simulation(lambda overrides: load_source(text, overrides, inputs, quiet), values, allow_large)


def from_dict(data: dict, values: Mapping[str, object] | None = None, *, base_dir: Path | str | None = None,
              allow_large: bool = False, quiet: bool = True) -> "Simulation":
    """A scenario built in code: `data` is the table a scenario file holds (docs/scenarios.md) -- instances,
    connections, experiment, record, metrics... Relative FMU paths are taken from base_dir (default: the
    working directory); our FMUs are named as in a file (fmu = "VSJPlant") and built first."""
    table = copy.deepcopy(data)
    return Simulation(lambda overrides: load_table(table, overrides, base_dir, quiet), values, allow_large)


@dataclass
class SweepRun:
    """One combination of a sweep: its label ("tau_L=2"), its result (None if it failed before its first
    sample), the error that ended it ("" if none) and the scenario's metrics of it."""
    label: str
    result: RunResult | None
    error: str = ""
    metrics: list[MetricResult] = field(default_factory=list)


class Simulation:
    """A checked scenario, to run as often as wanted. set() changes values; the scenario is re-read and checked
    with them before the next run, exactly as `vsj-cosim run --set` reads it, so a run here is the CLI's run."""

    def __init__(self, read: Callable[[list[str]], Scenario], values: Mapping[str, object] | None = None,
                 allow_large: bool = False):
        self._read = read
        self._overrides: list[str] = []
        self._allow_large = allow_large
        self._scenario: Scenario | None = None
        self.set(dict(values or {}))
        _ = self.scenario  # errors in the file now, not at the first run

    @property
    def scenario(self) -> Scenario:
        """The checked vsj_cosim.system.scenario.Scenario, with the values set so far."""
        if self._scenario is None:
            from ..system.limits import check_limits  # noqa: PLC0415

            sc = self._read(list(self._overrides))
            check_limits(sc, self._allow_large)
            self._scenario = sc
        return self._scenario

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def recorded(self) -> list[str]:
        """The variables a run records ("inst.var"), in its results' order."""
        return list(self.scenario.experiment.record)

    def set(self, values: Mapping[str, object] | str, value: object = None) -> "Simulation":
        """Set parameter or input start values ("inst.var") and experiment keys ("experiment.stop_time"):
        set("plant.tau_L", 1.5) or set({"plant.tau_L": 1.5, "experiment.step": 1e-3}). Returns self. The
        scenario is checked with them at once (ScenarioError, and nothing set, for a bad one). The value's type
        is its TOML type (1.5 a Real, 3 an Integer, True a Boolean, "x" a String)."""
        items = {values: value} if isinstance(values, str) else dict(values)
        added = []
        for name, v in items.items():
            if not isinstance(name, str) or "." not in name:
                raise ScenarioError(None, f"set({name!r})", "expected \"inst.var\" or \"experiment.key\"")
            added.append(f"{name}={_toml_literal(name, v)}")
        if added:
            kept, scenario = list(self._overrides), self._scenario
            self._overrides += added
            self._scenario = None
            try:
                _ = self.scenario  # checked now: a bad value is refused here and the Simulation stays as it was
            except ScenarioError:
                self._overrides, self._scenario = kept, scenario
                raise
        return self

    def run(self, *, engine: str = "c", observers: Sequence[Observer] = (),
            progress: Callable[[float], None] | None = None, log: Callable[[str], None] | None = None,
            out: Path | str | None = None, formats: Sequence[str] = ("csv",), plots: bool = True) -> RunResult:
        """Run the scenario once (a scenario with a sweep: use sweep()). Returns the result:
        result["inst.var"] (numpy arrays, one sample per row), result.time, result.unit(name),
        result.to_pandas(). Raises vsj_cosim.errors.SimulationError (its .partial: the rows recorded up to
        the failure). engine "c" (the compiled loop) or "python"; the records are identical. observers:
        vsj_cosim.master.observer.Observer objects (CsvFile, TimeSeries, MetricsObserver or your own).
        log(message): the FMUs' warnings and notes (default: stderr). out: also write the result set
        `vsj-cosim run --out` writes into that folder (results files of `formats`, metrics.json,
        scenario.resolved.toml, with `plots` the figures and report.html; vsj_cosim.api.write_result_set)."""
        from ..master.run import run_scenario  # noqa: PLC0415

        sc = self.scenario
        if sc.study.sweep:
            raise ScenarioError(sc.path, "sweep", f"the scenario has a sweep of {len(sc.combinations())} "
                                "combinations: sweep() runs them (run() runs a scenario without one)")
        if out is not None:
            from .result_set import write_result_set  # noqa: PLC0415

            return write_result_set(sc, out, engine=engine, formats=formats, plots=plots, observers=observers,
                                    progress=progress, log=log)
        return run_scenario(sc, progress=progress, log=log, engine=engine, observers=observers)

    def metrics(self, result: RunResult | None) -> list[MetricResult]:
        """The scenario's metrics of a result (as metrics.json has them); none for a run without a step."""
        from ..study.metrics import metrics_of_run  # noqa: PLC0415

        return metrics_of_run(self.scenario.study.metrics, result)

    def sweep(self, parameters: Mapping[str, Iterable[object]] | None = None, *, mode: str = "product",
              jobs: int | None = None, engine: str = "c") -> list[SweepRun]:
        """Every combination of the scenario's [sweep], or of `parameters` ({"plant.tau_L": [1.0, 2.0]},
        mode "product" or "zip", as the file's [sweep] table), on `jobs` worker processes (default: one per
        core; 1: in this process). A combination's failure is in its SweepRun.error, not raised."""
        from ..master.run import check_engine  # noqa: PLC0415
        from ..study.metrics import metrics_of_run  # noqa: PLC0415
        from ..study.sweep import run_sweep  # noqa: PLC0415
        from ..system.limits import check_limits  # noqa: PLC0415
        from ..system.sections import parse_sweep  # noqa: PLC0415

        sc = self.scenario
        if parameters is not None:
            table = {"parameters": {k: list(v) for k, v in parameters.items()}, "mode": mode}
            sweep, sweep_mode, sweep_labels = parse_sweep(table, sc.path, sc.system.variables)
            sc = sc.with_study(sweep=sweep, sweep_mode=sweep_mode, sweep_labels=sweep_labels)
            check_limits(sc, self._allow_large)  # the number of combinations, as for a file's [sweep]
        if not sc.study.sweep:
            raise ScenarioError(sc.path, "sweep", "the scenario has no [sweep]: give sweep(parameters), or run()")
        check_engine(sc, engine)
        runs = run_sweep(sc.combinations(), jobs=jobs, engine=engine)
        return [SweepRun(run.label, run.result, run.error, metrics_of_run(sc.study.metrics, run.result))
                for run in runs]


def _toml_literal(name: str, value: object) -> str:
    """`value` as the TOML text `--set name=TEXT` would carry."""
    if hasattr(value, "item") and not isinstance(value, (list, tuple)):  # a numpy scalar: its Python value
        value = value.item()
    try:
        return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()
    except (TypeError, ValueError):
        raise ScenarioError(None, f"set({name!r})", f"{value!r} is not a TOML value (a number, boolean, string "
                            "or array of them)") from None
