"""Scenario files (TOML): parsing, validation against the FMUs' model descriptions, overrides, sweeps.

Every user error raises ScenarioError naming the file and the key path; nothing runs before the whole
scenario has been checked. docs/scenarios.md documents every key.
"""
from __future__ import annotations

import copy
import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import fmus
from .errors import ScenarioError
from .scenario_checks import (Value, article, base_type, check_sampling, check_table, check_times, describe,
                              join_key, only_once, split_ref, suggest, check_value)
from .variables import VariableInfo, log_categories, variable_table

ALGORITHMS = ("gauss-seidel", "jacobi")

# Allowed keys per table: key -> (python types, default). `...` marks a required key.
TOP_KEYS = {"name": (str, None), "description": (str, ""), "paper": (str, ""), "notes": (list, []),
            "experiment": (dict, ...), "instances": (dict, ...), "connections": (list, []),
            "record": (list, None), "sweep": (dict, None), "metrics": (list, []), "plots": (list, [])}
EXPERIMENT_KEYS = {"start_time": ((int, float), 0.0), "stop_time": ((int, float), ...),
                   "step": ((int, float), ...), "algorithm": (str, "gauss-seidel"),
                   "order": (list, None), "tolerance": ((int, float), None)}
INSTANCE_KEYS = {"fmu": (str, ...), "parameters": (dict, {}), "logging": (list, [])}
CONNECTION_KEYS = {"from": (str, ...), "to": (str, ...)}
SWEEP_KEYS = {"parameters": (dict, ...), "mode": (str, "product"), "labels": (list, None)}
METRIC_KINDS = {
    "tracking": {"signal", "reference", "from_time"},
    "step": {"signal", "reference", "band", "rise_low", "rise_high"},
    "final_value": {"signal", "window", "target"},
    "value_at": {"signal", "time"},
}
METRIC_COMMON = {"kind", "name", "paper", "note"}
PLOT_KEYS = {"figure": (str, ""), "title": (str, ...), "series": (list, ...), "labels": (list, None),
             "display_unit": (str, None), "ylabel": (str, None)}
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class InstanceSpec:
    fmu: Path
    parameters: dict[str, Value] = field(default_factory=dict)
    fmu_ref: str = ""            # as written in the file ("VSJPlant" or "path/x.fmu")
    logging: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Connection:
    src_instance: str
    src_variable: str
    dst_instance: str
    dst_variable: str

    @property
    def src(self) -> str:
        return f"{self.src_instance}.{self.src_variable}"

    @property
    def dst(self) -> str:
        return f"{self.dst_instance}.{self.dst_variable}"


@dataclass
class MetricSpec:
    kind: str
    name: str
    signal: str
    options: dict[str, Any]
    paper: dict[str, Value]
    note: str = ""


@dataclass
class PlotSpec:
    title: str
    series: list[str]
    figure: str = ""
    labels: list[str] | None = None
    display_unit: str | None = None
    ylabel: str | None = None


@dataclass
class Scenario:
    name: str
    description: str
    path: Path
    start_time: float
    stop_time: float
    step: float
    algorithm: str
    instances: dict[str, InstanceSpec]
    connections: list[Connection]
    record: list[str]
    order: list[str] | None = None
    tolerance: float | None = None
    paper: str = ""
    notes: list[str] = field(default_factory=list)
    sweep: dict[str, list[Value]] = field(default_factory=dict)
    sweep_mode: str = "product"
    metrics: list[MetricSpec] = field(default_factory=list)
    plots: list[PlotSpec] = field(default_factory=list)
    sweep_labels: list[str] | None = None
    variables: dict[str, dict[str, VariableInfo]] = field(default_factory=dict, repr=False)

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step))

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

    def combinations(self) -> list[tuple[str, "Scenario"]]:
        """One scenario per sweep combination (label, scenario); [("", self)] without a sweep."""
        if not self.sweep:
            return [("", self)]
        keys = list(self.sweep)
        if self.sweep_mode == "zip":
            rows = list(zip(*(self.sweep[k] for k in keys)))
        else:
            rows = list(itertools.product(*(self.sweep[k] for k in keys)))
        out = []
        for n_row, row in enumerate(rows):
            sc = copy.copy(self)
            sc.instances = {n: InstanceSpec(i.fmu, dict(i.parameters), i.fmu_ref, list(i.logging))
                            for n, i in self.instances.items()}
            parts = []
            for key, value in zip(keys, row):
                inst, var = key.split(".", 1)
                sc.instances[inst].parameters[var] = value
                parts.append(f"{var}={value:.6g}" if isinstance(value, float) else f"{var}={value}")
            sc.sweep = {}
            sc.sweep_labels = None
            label = self.sweep_labels[n_row] if self.sweep_labels else ", ".join(parts)
            out.append((label, sc))
        return out


# ------------------------------------------------------------------------------------------- parsing


def load_scenario(path: Path, overrides: list[str] | tuple[str, ...] = (), build: bool = True) -> Scenario:
    """Read, override and validate a scenario file. Raises ScenarioError (file + key path)."""
    path = Path(path).resolve()
    if not path.is_file():
        raise ScenarioError(path, "", "no such scenario file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not UTF-8 text: {exc}") from None
    apply_overrides(data, overrides, path)
    return validate(data, path, build=build)


def parse_value(text: str) -> Value:
    """A --set value: TOML syntax (1e-3, true, "s"), else the raw text as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides, path: Path) -> None:
    """`inst.var=value` sets a parameter/input start value; `experiment.key=value` an experiment key."""
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or "." not in key:
            raise ScenarioError(path, f"--set {item}", "expected inst.var=value or experiment.key=value")
        head, name = key.split(".", 1)
        value = parse_value(text.strip())
        if head == "experiment":
            data.setdefault("experiment", {})[name] = value
        else:
            instances = data.get("instances")
            if not isinstance(instances, dict) or head not in instances:
                known = ", ".join(sorted(instances)) if isinstance(instances, dict) else "none"
                raise ScenarioError(path, f"--set {key}", f"unknown instance '{head}' (instances: {known})")
            instances[head].setdefault("parameters", {})[name] = value


# ----------------------------------------------------------------------------------------- validation


def validate(data: dict, path: Path, build: bool = True) -> Scenario:
    top = check_table(data, TOP_KEYS, path, "")
    exp = check_table(top["experiment"], EXPERIMENT_KEYS, path, "experiment")
    name = top["name"] or path.stem
    if not NAME_RE.match(name):
        raise ScenarioError(path, "name", f"'{name}' must be letters, digits and _ (it names the output folder)")
    start, stop, step = float(exp["start_time"]), float(exp["stop_time"]), float(exp["step"])
    check_times(start, stop, step, path)
    if exp["algorithm"] not in ALGORITHMS:
        raise ScenarioError(path, "experiment.algorithm", f"'{exp['algorithm']}' is not one of {', '.join(ALGORITHMS)}")
    for i, note in enumerate(top["notes"]):
        if not isinstance(note, str):
            raise ScenarioError(path, f"notes[{i}]", f"expected a string, got {describe(note)}")

    instances, variables = _instances(top["instances"], path, build)
    connections = _connections(top["connections"], path, variables)
    order = exp["order"]
    if order is not None:
        if sorted(map(str, order)) != sorted(instances) or len(set(order)) != len(order):
            raise ScenarioError(path, "experiment.order", f"must list every instance once: {', '.join(instances)}")
    check_sampling(instances, variables, step, path)

    sweep, sweep_mode, sweep_labels = {}, "product", None
    if top["sweep"] is not None:
        sweep, sweep_mode, sweep_labels = _sweep(top["sweep"], path, variables)
    metrics = [_metric(m, path, f"metrics[{i}]", variables) for i, m in enumerate(top["metrics"])]
    plots = [_plot(p, path, f"plots[{i}]", variables) for i, p in enumerate(top["plots"])]

    record = _record(top["record"], path, variables)
    for ref in [m.signal for m in metrics] + [m.options["reference"] for m in metrics if m.options.get("reference")] \
            + [s for p in plots for s in p.series]:
        if ref not in record:
            record.append(ref)

    return Scenario(name=name, description=top["description"], path=path, start_time=start, stop_time=stop,
                    step=step, algorithm=exp["algorithm"], instances=instances, connections=connections,
                    record=record, order=list(order) if order else None,
                    tolerance=None if exp["tolerance"] is None else float(exp["tolerance"]),
                    paper=top["paper"], notes=list(top["notes"]), sweep=sweep, sweep_mode=sweep_mode,
                    metrics=metrics, plots=plots, sweep_labels=sweep_labels,
                    variables=variables)


def _instances(table: dict, path: Path, build: bool):
    if not isinstance(table, dict) or not table:
        raise ScenarioError(path, "instances", "expected at least one [instances.NAME] table")
    own = fmus.own_fmu_names()
    specs: dict[str, InstanceSpec] = {}
    for name, raw in table.items():
        where = f"instances.{name}"
        if not NAME_RE.match(name):
            raise ScenarioError(path, where, "instance names must be letters, digits and _ (no dots)")
        t = check_table(raw, INSTANCE_KEYS, path, where)
        ref = t["fmu"]
        if ref.endswith(".fmu"):
            fmu = fmus.resolve_fmu(ref, path)
            if not fmu.is_file():
                raise ScenarioError(path, f"{where}.fmu", f"missing FMU: {fmu} does not exist")
        elif ref in own:
            fmu = fmus.own_fmu_path(ref)
        else:
            raise ScenarioError(path, f"{where}.fmu", f"missing FMU: '{ref}' is neither a path ending in .fmu nor one "
                                f"of this repository's FMUs ({', '.join(own) or 'none under fmu_src/'})")
        specs[name] = InstanceSpec(fmu=fmu, parameters=dict(t["parameters"]), fmu_ref=ref, logging=list(t["logging"]))
    if build:
        fmus.ensure_built([s.fmu_ref for s in specs.values() if not s.fmu_ref.endswith(".fmu")])
    variables: dict[str, dict[str, VariableInfo]] = {}
    once: dict[Path, str] = {}
    for name, spec in specs.items():
        if spec.fmu in once and only_once(spec.fmu):
            raise ScenarioError(path, f"instances.{name}.fmu", f"{spec.fmu.name} declares "
                                f"canBeInstantiatedOnlyOncePerProcess and is already used by instance '{once[spec.fmu]}'")
        once.setdefault(spec.fmu, name)
        try:
            variables[name] = variable_table(spec.fmu)
        except Exception as exc:  # a corrupt or non-FMI-2.0-CS file
            raise ScenarioError(path, f"instances.{name}.fmu", f"cannot read {spec.fmu}: {exc}") from None
        for key, value in spec.parameters.items():
            where = join_key(f"instances.{name}.parameters", key)
            if key not in variables[name]:
                raise ScenarioError(path, where, f"unknown variable '{key}' of instance '{name}' "
                                    f"({spec.fmu.name}){suggest(key, variables[name])}")
            spec.parameters[key] = check_value(variables[name][key], value, path, where)
        cats = set(log_categories(spec.fmu))
        for i, cat in enumerate(spec.logging):
            if cat not in cats:
                raise ScenarioError(path, f"instances.{name}.logging[{i}]",
                                    f"unknown log category {cat!r} (the FMU declares: {', '.join(sorted(cats)) or 'none'})")
    return specs, variables


def _connections(items: list, path: Path, variables) -> list[Connection]:
    out, seen = [], {}
    for i, raw in enumerate(items):
        where = f"connections[{i}]"
        t = check_table(raw, CONNECTION_KEYS, path, where)
        si, sv = split_ref(t["from"], path, f"{where}.from", variables)
        di, dv = split_ref(t["to"], path, f"{where}.to", variables)
        s, d = variables[si][sv], variables[di][dv]
        ends = f"{t['from']} -> {t['to']}"
        if s.causality != "output":
            raise ScenarioError(path, where, f"bad connection {ends}: the source {t['from']} is {article(s.causality)} "
                                f"{s.causality}, not an output")
        if d.causality != "input":
            raise ScenarioError(path, where, f"bad connection {ends}: the destination {t['to']} is "
                                f"{article(d.causality)} {d.causality}, not an input")
        if base_type(s.type) != base_type(d.type):
            raise ScenarioError(path, where, f"bad connection {ends}: type mismatch, {t['from']} is {s.type} but "
                                f"{t['to']} is {d.type}")
        if s.unit and d.unit and not s.same_unit(d):
            raise ScenarioError(path, where, f"bad connection {ends}: unit mismatch, {t['from']} is in '{s.unit}' "
                                f"but {t['to']} is in '{d.unit}'")
        if t["to"] in seen:
            raise ScenarioError(path, where, f"bad connection {ends}: input {t['to']} is already driven by "
                                f"{seen[t['to']]}")
        seen[t["to"]] = t["from"]
        out.append(Connection(si, sv, di, dv))
    return out


def _sweep(table: dict, path: Path, variables):
    t = check_table(table, SWEEP_KEYS, path, "sweep")
    if t["mode"] not in ("product", "zip"):
        raise ScenarioError(path, "sweep.mode", f"'{t['mode']}' is not one of product, zip")
    out: dict[str, list[Value]] = {}
    for key, values in t["parameters"].items():
        where = join_key("sweep.parameters", key)
        inst, var = split_ref(key, path, where, variables)
        if not isinstance(values, list) or not values:
            raise ScenarioError(path, where, f"expected a non-empty array of values, got {describe(values)}")
        out[key] = [check_value(variables[inst][var], v, path, f"{where}[{i}]") for i, v in enumerate(values)]
    if not out:
        raise ScenarioError(path, "sweep.parameters", "lists no parameter")
    if t["mode"] == "zip" and len({len(v) for v in out.values()}) > 1:
        raise ScenarioError(path, "sweep.parameters", "mode 'zip' needs arrays of equal length")
    labels = t["labels"]
    if labels is not None:
        n = len(next(iter(out.values()))) if t["mode"] == "zip" else math.prod(len(v) for v in out.values())
        if len(labels) != n or not all(isinstance(x, str) for x in labels):
            raise ScenarioError(path, "sweep.labels", f"expected {n} strings, one per combination")
    return out, t["mode"], labels


def _metric(raw: Any, path: Path, where: str, variables) -> MetricSpec:
    if not isinstance(raw, dict):
        raise ScenarioError(path, where, f"expected a table, got {describe(raw)}")
    kind = raw.get("kind")
    if kind not in METRIC_KINDS:
        raise ScenarioError(path, f"{where}.kind", f"expected one of {', '.join(METRIC_KINDS)}, got {describe(kind)}")
    allowed = METRIC_KINDS[kind] | METRIC_COMMON
    for key in raw:
        if key not in allowed:
            raise ScenarioError(path, f"{where}.{key}", f"unknown key for a '{kind}' metric (allowed: "
                                f"{', '.join(sorted(allowed))})")
    if "signal" not in raw:
        raise ScenarioError(path, f"{where}.signal", "required key is missing")
    split_ref(raw["signal"], path, f"{where}.signal", variables)
    options: dict[str, Any] = {}
    for key in METRIC_KINDS[kind] - {"signal"}:
        if key not in raw:
            continue
        value = raw[key]
        if key == "reference":
            split_ref(value, path, f"{where}.reference", variables)
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(path, f"{where}.{key}", f"expected a number, got {describe(value)}")
        options[key] = value
    if kind in ("tracking", "step") and "reference" not in options:
        raise ScenarioError(path, f"{where}.reference", "required key is missing")
    if kind == "value_at" and "time" not in options:
        raise ScenarioError(path, f"{where}.time", "required key is missing")
    paper = raw.get("paper", {})
    if not isinstance(paper, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float, str))
                                          for v in paper.values()):
        raise ScenarioError(path, f"{where}.paper", "expected a table of numbers or strings")
    note = raw.get("note", "")
    if not isinstance(note, str):
        raise ScenarioError(path, f"{where}.note", f"expected a string, got {describe(note)}")
    name = raw.get("name", f"{kind} {raw['signal']}")
    if not isinstance(name, str):
        raise ScenarioError(path, f"{where}.name", f"expected a string, got {describe(name)}")
    return MetricSpec(kind=kind, name=name, signal=raw["signal"], options=options, paper=dict(paper), note=note)


def _plot(raw: Any, path: Path, where: str, variables) -> PlotSpec:
    t = check_table(raw, PLOT_KEYS, path, where)
    for i, ref in enumerate(t["series"]):
        split_ref(ref, path, f"{where}.series[{i}]", variables)
    if t["labels"] is not None and len(t["labels"]) != len(t["series"]):
        raise ScenarioError(path, f"{where}.labels", "needs one label per series")
    from .units import DISPLAY_UNITS
    if t["display_unit"] is not None and t["display_unit"] not in DISPLAY_UNITS:
        raise ScenarioError(path, f"{where}.display_unit", f"unknown display unit '{t['display_unit']}' "
                            f"(known: {', '.join(DISPLAY_UNITS)})")
    return PlotSpec(title=t["title"], series=list(t["series"]), figure=t["figure"], labels=t["labels"],
                    display_unit=t["display_unit"], ylabel=t["ylabel"])


def _record(items: list | None, path: Path, variables) -> list[str]:
    if items is None:  # default: every (non-String) output of every instance
        return [f"{i}.{v}" for i, table in variables.items() for v, info in table.items()
                if info.causality == "output" and info.type != "String"]
    out: list[str] = []
    for i, ref in enumerate(items):
        where = f"record[{i}]"
        if isinstance(ref, str) and ref.endswith(".*"):
            inst = ref[:-2]
            if inst not in variables:
                raise ScenarioError(path, where, f"unknown instance '{inst}' in '{ref}'")
            out += [f"{inst}.{v}" for v, info in variables[inst].items()
                    if info.causality == "output" and info.type != "String"]
            continue
        inst, var = split_ref(ref, path, where, variables)
        if variables[inst][var].type == "String":
            raise ScenarioError(path, where, f"'{ref}' is a String variable; only Real, Integer, Boolean and "
                                "Enumeration variables can be recorded")
        out.append(ref)
    return list(dict.fromkeys(out))


def override_scenario(sc: Scenario, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Apply `inst.var=value` / `experiment.stop_time|step|start_time|algorithm=value` to a loaded Scenario
    (used for scenarios that do not come from a TOML file, e.g. an .ssp)."""
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        where = f"--set {key}"
        if not sep or "." not in key:
            raise ScenarioError(sc.path, f"--set {item}", "expected inst.var=value or experiment.key=value")
        head, name = key.split(".", 1)
        value = parse_value(text.strip())
        if head == "experiment":
            if name == "algorithm":
                if value not in ALGORITHMS:
                    raise ScenarioError(sc.path, where, f"{value!r} is not one of {', '.join(ALGORITHMS)}")
                sc.algorithm = value
                continue
            if name not in ("start_time", "stop_time", "step"):
                raise ScenarioError(sc.path, where, "only start_time, stop_time, step and algorithm can be overridden")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ScenarioError(sc.path, where, f"expected a number, got {describe(value)}")
            setattr(sc, name, float(value))
            continue
        if head not in sc.instances:
            raise ScenarioError(sc.path, where, f"unknown instance '{head}' (instances: {', '.join(sc.instances)})")
        table = sc.variables[head]
        if name not in table:
            raise ScenarioError(sc.path, where, f"unknown variable '{name}' of instance '{head}'{suggest(name, table)}")
        sc.instances[head].parameters[name] = check_value(table[name], value, sc.path, where)
    check_times(sc.start_time, sc.stop_time, sc.step, sc.path)
    check_sampling(sc.instances, sc.variables, sc.step, sc.path)
    return sc
