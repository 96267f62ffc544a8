"""Scenario files (TOML): reading, overrides, the top-level and [experiment] checks, sweeps.
The other sections are checked in vsj_cosim.system.sections.

A checked Scenario is frozen and in four parts, each read by the code it concerns: `system` (SystemStructure:
instances, connections, variables), `experiment` (Experiment: times, step, algorithm, record, tolerances,
iterate), `study` (Study: sweep, metrics, plots, paper notes, uncertainty) and `options` (RunOptions). A
changed scenario is a copy: sc.with_experiment(stop_time=...), sc.with_system(instances=...), ...

Every user error raises ScenarioError naming the file and the key path; nothing runs before the whole
scenario has been checked. docs/scenarios.md documents every key.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ScenarioError
from ..fmi import fmus
from .defaults import fill_experiment, tolerances
from .needs import check_needed_inputs
from .checks import (Value, Variables, as_float, check_sampling, check_table, check_times, check_value, describe,
                     suggest)
# The section specs are part of this module's interface (vsj_cosim.study.metrics, .plots, .runner use them).
from .uncertainty import Uncertain, check_against_sweep, parse_uncertainty
from .algorithm_spec import AdaptiveSpec, check_algorithm_keys
from .sections import (NAME_RE, Connection, check_metric_times, InstanceSpec, IterateSpec, MetricSpec, PlotSpec,
                       parse_connections, parse_instances, parse_iterate, parse_metric, parse_plot, parse_record,
                       parse_sweep, read_inputs)

ALGORITHMS = ("gauss-seidel", "jacobi")

# Allowed keys per table: key -> (python types, default). `...` marks a required key.
TOP_KEYS = {"name": (str, None), "description": (str, ""), "paper": (str, ""), "notes": (list, []),
            "experiment": (dict, ...), "instances": (dict, ...), "connections": (list, []),
            "record": (list, None), "sweep": (dict, None), "metrics": (list, []), "plots": (list, []),
            "uncertainty": (dict, None)}
EXPERIMENT_KEYS = {"start_time": ((int, float), None), "stop_time": ((int, float), None),
                   "step": ((int, float), None), "algorithm": (str, "gauss-seidel"),
                   "order": (list, None), "tolerance": ((int, float), None), "on_nonfinite": (str, "stop"),
                   "record_interval": ((int, float), None), "reuse_instances": (bool, True),
                   "iterate": (dict, None), "adaptive": (dict, None)}
ON_NONFINITE = ("stop", "warn")


@dataclass(frozen=True)
class SystemStructure:
    """What is simulated: the instances (FMU, parameters, inputs), the connections between them and every
    variable of every instance (inst -> name -> vsj_cosim.fmi.variables.VariableInfo)."""
    instances: dict[str, InstanceSpec]
    connections: list[Connection]
    variables: Variables = field(default_factory=dict, repr=False)

    def unit(self, name: str) -> str:
        """The declared unit; an output without one takes the unit of the inputs it drives (e.g. VSJSignal.y)."""
        inst, var = name.split(".", 1)
        unit = self.variables[inst][var].unit
        if unit:
            return unit
        driven = {self.variables[c.dst_instance][c.dst_variable].unit for c in self.connections
                  if c.src_instance == inst and c.src_variable == var}
        driven.discard("")
        return driven.pop() if len(driven) == 1 else ""

    def copied_instances(self) -> dict[str, InstanceSpec]:
        """The instances with their own parameter tables and logging lists, to change without changing these."""
        return {n: dataclasses.replace(i, parameters=dict(i.parameters), logging=list(i.logging))
                for n, i in self.instances.items()}


@dataclass(frozen=True)
class Experiment:
    """How it is simulated ([experiment]): times in s, the communication step, the algorithm and its
    settings, what is recorded and how often, the tolerances the FMUs are set up with."""
    start_time: float
    stop_time: float
    step: float
    algorithm: str = "gauss-seidel"
    record: list[str] = field(default_factory=list)
    order: list[str] | None = None
    tolerance: float | None = None
    record_interval: float | None = None  # record every record_interval / step-th row (None: every row)
    iterate: IterateSpec | None = None  # [experiment.iterate]: algebraic loops iterated (both loops)
    adaptive: AdaptiveSpec | None = None  # [experiment.adaptive]: error-controlled communication step
    origins: dict[str, str] = field(default_factory=dict)  # experiment key -> where its value came from
    tolerances: dict[str, float | None] = field(default_factory=dict)  # instance -> tolerance it is given

    def tolerance_of(self, inst: str) -> float | None:
        """The tolerance instance `inst` is set up with: the scenario's, else its FMU's default."""
        return self.tolerance if self.tolerance is not None else self.tolerances.get(inst)

    @property
    def record_every(self) -> int:
        """Rows kept: every record_every-th communication point (record_interval / step)."""
        return 1 if self.record_interval is None else int(round(self.record_interval / self.step))

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step))

    def origin_lines(self) -> list[str]:
        """For the run header: experiment values not written in the scenario, and where they came from."""
        lines = [f"  {key} = {getattr(self, key):g} s from the {origin}"
                 for key, origin in self.origins.items() if origin != "scenario"]
        if self.tolerance is None:
            own = {n: t for n, t in self.tolerances.items() if t is not None}
            if own:
                lines.append("  tolerance: each FMU's DefaultExperiment tolerance (" +
                             ", ".join(f"{n}: {t:g}" for n, t in own.items()) + ")")
        return lines


@dataclass(frozen=True)
class Study:
    """What is made of the runs: the sweep (its values, "product" or "zip", its labels), the metrics and plots,
    the paper's figure and notes, and the [uncertainty] `run --monte-carlo` samples ("inst.var" -> its
    distribution; a plain run uses the nominal values)."""
    sweep: dict[str, list[Value]] = field(default_factory=dict)
    sweep_mode: str = "product"
    sweep_labels: list[str] | None = None
    metrics: list[MetricSpec] = field(default_factory=list)
    plots: list[PlotSpec] = field(default_factory=list)
    paper: str = ""
    notes: list[str] = field(default_factory=list)
    uncertainty: dict[str, Uncertain] = field(default_factory=dict)


@dataclass(frozen=True)
class RunOptions:
    """How a run behaves, whatever it simulates: a NaN/Inf output "stop"s the run (exit 1) or "warn"s and
    carries on; a sweep worker resets the previous combination's instances (fmi2Reset) or instantiates afresh;
    `vsj-cosim run --real-time FACTOR` paces the stepping (not a file key). The engine and the result formats
    are chosen per run (run_scenario's engine, vsj_cosim.output.run_folder.OutputOptions)."""
    on_nonfinite: str = "stop"
    reuse_instances: bool = True
    real_time: float | None = None


@dataclass(frozen=True)
class Scenario:
    """A checked scenario: its name (it names the output folder), the file it came from, and its four parts.
    Frozen: a changed scenario is a new one (with_experiment(stop_time=...), dataclasses.replace)."""
    name: str
    description: str
    path: Path
    system: SystemStructure
    experiment: Experiment
    study: Study = field(default_factory=Study)
    options: RunOptions = field(default_factory=RunOptions)

    def with_system(self, **changes) -> "Scenario":
        return dataclasses.replace(self, system=dataclasses.replace(self.system, **changes))

    def with_experiment(self, **changes) -> "Scenario":
        return dataclasses.replace(self, experiment=dataclasses.replace(self.experiment, **changes))

    def with_study(self, **changes) -> "Scenario":
        return dataclasses.replace(self, study=dataclasses.replace(self.study, **changes))

    def with_options(self, **changes) -> "Scenario":
        return dataclasses.replace(self, options=dataclasses.replace(self.options, **changes))

    def combinations(self) -> list[tuple[str, "Scenario"]]:
        """One scenario per sweep combination (label, scenario); [("", self)] without a sweep."""
        study = self.study
        if not study.sweep:
            return [("", self)]
        keys = list(study.sweep)
        if study.sweep_mode == "zip":
            rows = list(zip(*(study.sweep[k] for k in keys)))
        else:
            rows = list(itertools.product(*(study.sweep[k] for k in keys)))
        alone = self.with_study(sweep={}, sweep_labels=None)
        out = []
        for n_row, row in enumerate(rows):
            instances = self.system.copied_instances()
            parts = []
            for key, value in zip(keys, row):
                inst, var = key.split(".", 1)
                instances[inst].parameters[var] = value
                parts.append(f"{var}={value:.6g}" if isinstance(value, float) else f"{var}={value}")
            label = study.sweep_labels[n_row] if study.sweep_labels else ", ".join(parts)
            out.append((label, alone.with_system(instances=instances)))
        return out


# ------------------------------------------------------------------------------------------- parsing


def load_scenario(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read, override and validate a scenario file. Raises ScenarioError (file + key path).
    Our FMUs must be built already (own_fmus_of + fmus.build; the CLI does that first)."""
    try:
        path = Path(path).resolve()
        found = path.is_file()
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot use the path: {exc.strerror}") from None
    if not found:
        raise ScenarioError(path, "", "no such scenario file")
    data = read_toml(path)
    apply_overrides(data, overrides, path)
    return validate(data, path)


def read_toml(path: Path) -> dict:
    """The file's TOML table; ScenarioError for a file that is not UTF-8, not TOML, or nested so deeply that
    the parser (tomllib recurses once per level) cannot read it."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not UTF-8 text: {exc}") from None
    except RecursionError:
        raise ScenarioError(path, "", "arrays or tables nested too deeply to read (a scenario needs at most "
                            "a few levels)") from None
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read the file: {exc.strerror}") from None


def own_fmus_of(path: Path) -> list[str]:
    """The names of this package's FMUs that a scenario file uses (to build them before loading it);
    [] for a file that cannot be read (load_scenario then reports what is wrong with it)."""
    try:
        instances = tomllib.loads(Path(path).read_text(encoding="utf-8")).get("instances", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
        return []
    if not isinstance(instances, dict):
        return []
    refs = {t.get("fmu") for t in instances.values() if isinstance(t, dict)}
    return sorted(r for r in refs if isinstance(r, str) and r in fmus.own_fmu_names())


def single_fmu_scenario(fmu: Path, overrides: list[str] | tuple[str, ...] = (), inputs: Path | None = None) -> Scenario:
    """`vsj-cosim run X.fmu`: the FMU alone, with its DefaultExperiment, every output recorded, like
    `fmpy simulate`. Overrides are `var=value` (a variable of the FMU; names may contain dots) or
    `experiment.key=value`; `inputs` an input table (a path relative to the working folder)."""
    fmu = Path(fmu).resolve()
    if not fmu.is_file():
        raise ScenarioError(fmu, "", "no such FMU file")
    inst = re.sub(r"[^A-Za-z0-9_]", "_", fmu.stem)
    inst = inst if NAME_RE.match(inst) else f"fmu_{inst}"
    table: dict = {"fmu": str(fmu), "parameters": {}}
    if inputs is not None:
        table["inputs"] = str(Path(inputs).resolve())
    data: dict = {"name": inst, "experiment": {}, "instances": {inst: table}}
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(fmu, f"--set {item}", "expected var=value or experiment.key=value")
        if key.startswith("experiment."):
            data["experiment"][key.split(".", 1)[1]] = parse_value(text.strip())
        else:
            table["parameters"][key.removeprefix(f"{inst}.")] = parse_value(text.strip())
    try:
        return validate(data, fmu)
    except ScenarioError as exc:
        # An FMU run alone has no experiment table to edit: name the option that gives the missing value
        # (issue 25: the message said experiment.step, as if a scenario file lacked it).
        option = SINGLE_FMU_OPTIONS.get(exc.key)
        if option is None or "required key is missing" not in exc.message:
            raise
        attribute = {"experiment.step": "stepSize", "experiment.stop_time": "stopTime"}[exc.key]
        raise ScenarioError(fmu, f"{option} ({exc.key})", f"the FMU's DefaultExperiment declares no {attribute}: "
                            f"give it with {option} VALUE (or --set {exc.key}=VALUE)") from None


# The command-line options of `vsj-cosim run X.fmu` that give the experiment keys an FMU may not declare.
SINGLE_FMU_OPTIONS = {"experiment.step": "--step", "experiment.stop_time": "--stop-time"}


def own_fmu_builds(path: Path) -> dict[int, list[str]]:
    """FMI version -> the names of this package's FMUs a scenario file uses in that version
    (`fmi_version = 3` on an instance picks the FMI 3.0 build); {} for a file that cannot be read."""
    try:
        instances = tomllib.loads(Path(path).read_text(encoding="utf-8")).get("instances", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
        return {}
    return fmu_builds_of(instances)


def fmu_builds_of(instances: object) -> dict[int, list[str]]:
    """own_fmu_builds for a scenario's `instances` table, as read (anything not a table of tables: {})."""
    if not isinstance(instances, dict):
        return {}
    own = set(fmus.own_fmu_names())
    out: dict[int, set[str]] = {}
    for t in instances.values():
        if isinstance(t, dict) and isinstance(t.get("fmu"), str) and t["fmu"] in own:
            version = t.get("fmi_version", 2)
            out.setdefault(version if version in (2, 3) else 2, set()).add(t["fmu"])
    return {v: sorted(names) for v, names in sorted(out.items())}


def parse_value(text: str) -> Value:
    """A --set value: TOML syntax (1e-3, true, "s"), else the raw text as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ScenarioError(None, f"--set ...={text[:20]}...", "the value is nested too deeply") from None


def split_override(item: str, path: Path | None) -> tuple[str, str, Value]:
    """`head.name=value` -> (head, name, value); head is an instance name or "experiment"."""
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or "." not in key:
        raise ScenarioError(path, f"--set {item}", "expected inst.var=value or experiment.key=value")
    head, name = key.split(".", 1)
    return head, name, parse_value(text.strip())


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...], path: Path) -> None:
    """`inst.var=value` sets a parameter/input start value; `experiment.key=value` an experiment key."""
    for item in overrides:
        head, name, value = split_override(item, path)
        key = f"{head}.{name}"
        if head == "experiment":
            exp = data.setdefault("experiment", {})
            if not isinstance(exp, dict):
                raise ScenarioError(path, "experiment", f"expected a table, got {describe(exp)} (--set {key} "
                                    "sets a key of it)")
            exp[name] = value
        else:
            instances = data.get("instances")
            if not isinstance(instances, dict) or head not in instances:
                known = ", ".join(sorted(instances)) if isinstance(instances, dict) else "none"
                raise ScenarioError(path, f"--set {key}", f"unknown instance '{head}' (instances: {known})")
            if not isinstance(instances[head], dict):
                raise ScenarioError(path, f"instances.{head}", f"expected a table, got "
                                    f"{describe(instances[head])} (--set {key} sets one of its parameters)")
            params = instances[head].setdefault("parameters", {})
            if not isinstance(params, dict):
                raise ScenarioError(path, f"instances.{head}.parameters", f"expected a table, got "
                                    f"{describe(params)} (--set {key} sets a key of it)")
            params[name] = value


# ----------------------------------------------------------------------------------------- validation


def validate(data: dict, path: Path) -> Scenario:
    top = check_table(data, TOP_KEYS, path, "")
    exp = check_table(top["experiment"], EXPERIMENT_KEYS, path, "experiment")
    name = top["name"] or path.stem
    if not NAME_RE.match(name):
        raise ScenarioError(path, "name", f"'{name}' must be letters, digits and _ (it names the output folder)")
    if exp["on_nonfinite"] not in ON_NONFINITE:
        raise ScenarioError(path, "experiment.on_nonfinite", f"'{exp['on_nonfinite']}' is not one of "
                            f"{', '.join(ON_NONFINITE)}")
    if exp["algorithm"] not in ALGORITHMS:
        raise ScenarioError(path, "experiment.algorithm", f"'{exp['algorithm']}' is not one of {', '.join(ALGORITHMS)}")
    for i, note in enumerate(top["notes"]):
        if not isinstance(note, str):
            raise ScenarioError(path, f"notes[{i}]", f"expected a string, got {describe(note)}")

    instances, variables = parse_instances(top["instances"], path)
    origins = fill_experiment(exp, instances, path)
    start, stop, step = (as_float(exp[k], path, f"experiment.{k}") for k in ("start_time", "stop_time", "step"))
    check_times(start, stop, step, path)
    record_interval = exp["record_interval"]
    if record_interval is not None:
        record_interval = as_float(record_interval, path, "experiment.record_interval")
        ratio = record_interval / step
        if not 1 <= ratio < 1e15 or abs(ratio - round(ratio)) > 1e-6 or round(ratio) > round((stop - start) / step):
            raise ScenarioError(path, "experiment.record_interval", f"{record_interval:g} s must be a whole "
                                f"multiple of the step {step:g} s, and not longer than the run")
    connections = parse_connections(top["connections"], path, variables)
    read_inputs(instances, connections, variables)
    tolerance = None
    if exp["tolerance"] is not None:
        tolerance = as_float(exp["tolerance"], path, "experiment.tolerance")
        if not (math.isfinite(tolerance) and tolerance > 0):
            raise ScenarioError(path, "experiment.tolerance", f"expected a positive finite number, got {tolerance:g}")
    order = exp["order"]
    if order is not None:
        if sorted(map(str, order)) != sorted(instances) or len(set(order)) != len(order):
            raise ScenarioError(path, "experiment.order", f"must list every instance once: {', '.join(instances)}")
    check_sampling(instances, variables, step, path)

    sweep, sweep_mode, sweep_labels = {}, "product", None
    if top["sweep"] is not None:
        sweep, sweep_mode, sweep_labels = parse_sweep(top["sweep"], path, variables)
    check_needed_inputs(instances, connections, variables, sweep, path)
    uncertainty: dict[str, Uncertain] = {}
    if top["uncertainty"] is not None:
        uncertainty = parse_uncertainty(top["uncertainty"], path, variables,
                                        {n: i.parameters for n, i in instances.items()})
        check_against_sweep(uncertainty, sweep, path)
    metrics = [parse_metric(m, path, f"metrics[{i}]", variables) for i, m in enumerate(top["metrics"])]
    check_metric_times(metrics, start, stop, path)
    plots = [parse_plot(p, path, f"plots[{i}]", variables) for i, p in enumerate(top["plots"])]

    record = parse_record(top["record"], path, variables)
    for ref in [m.signal for m in metrics] + [m.options["reference"] for m in metrics if m.options.get("reference")] \
            + [s for p in plots for s in p.series]:
        if ref not in record:
            record.append(ref)

    iterate = parse_iterate(exp["iterate"], path) if exp["iterate"] is not None else None
    if iterate is not None:
        for inst, spec in instances.items():
            cs = fmus.model_description(spec.fmu).coSimulation
            if not getattr(cs, "canGetAndSetFMUstate", False):
                raise ScenarioError(path, "experiment.iterate", f"instance '{inst}' ({spec.fmu.name}) cannot get and "
                                    "set its state (its model description does not say canGetAndSetFMUstate = "
                                    "true): an iterated step restores every instance's state")
    adaptive = check_algorithm_keys(exp, instances, start, stop, step, path)

    experiment = Experiment(start_time=start, stop_time=stop, step=step, algorithm=exp["algorithm"], record=record,
                            order=list(order) if order else None, tolerance=tolerance,
                            record_interval=record_interval, iterate=iterate, adaptive=adaptive, origins=origins,
                            tolerances=tolerances(tolerance, instances))
    study = Study(sweep=sweep, sweep_mode=sweep_mode, sweep_labels=sweep_labels, metrics=metrics, plots=plots,
                  paper=top["paper"], notes=list(top["notes"]), uncertainty=uncertainty)
    return Scenario(name=name, description=top["description"], path=path,
                    system=SystemStructure(instances=instances, connections=connections, variables=variables),
                    experiment=experiment, study=study,
                    options=RunOptions(on_nonfinite=exp["on_nonfinite"], reuse_instances=exp["reuse_instances"]))


def override_scenario(sc: Scenario, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Apply `inst.var=value` / `experiment.stop_time|step|start_time|algorithm=value` to a loaded Scenario
    (used for scenarios that do not come from a TOML file, e.g. an .ssp)."""
    changes: dict[str, object] = {}
    for item in overrides:
        head, name, value = split_override(item, sc.path)
        where = f"--set {head}.{name}"
        if head == "experiment":
            if name == "algorithm":
                if value not in ALGORITHMS:
                    raise ScenarioError(sc.path, where, f"{value!r} is not one of {', '.join(ALGORITHMS)}")
                changes["algorithm"] = value
                continue
            if name not in ("start_time", "stop_time", "step"):
                raise ScenarioError(sc.path, where, "only start_time, stop_time, step and algorithm can be overridden")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ScenarioError(sc.path, where, f"expected a number, got {describe(value)}")
            changes[name] = as_float(value, sc.path, where)
            continue
        if head not in sc.system.instances:
            raise ScenarioError(sc.path, where, f"unknown instance '{head}' (instances: "
                                f"{', '.join(sc.system.instances)})")
        table = sc.system.variables[head]
        if name not in table:
            raise ScenarioError(sc.path, where, f"unknown variable '{name}' of instance '{head}'{suggest(name, table)}")
        sc.system.instances[head].parameters[name] = check_value(table[name], value, sc.path, where)
    sc = sc.with_experiment(**changes) if changes else sc
    exp = sc.experiment
    check_times(exp.start_time, exp.stop_time, exp.step, sc.path)
    check_sampling(sc.system.instances, sc.system.variables, exp.step, sc.path)
    return sc
