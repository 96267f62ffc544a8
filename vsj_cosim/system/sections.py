"""The sections of a scenario file below [experiment]: [instances.*], [[connections]], [sweep],
[[metrics]], [[plots]] and record, each checked against the FMUs' variables and turned into its spec.

Each parser raises ScenarioError naming the file and the key path; vsj_cosim.system.scenario.validate calls
them in order and assembles the Scenario.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..fmi import fmus
from ..errors import ScenarioError
from ..fmi.types import base_type
from .checks import (Value, Variables, article, as_float, check_table, check_value, describe, join_key,
                              only_once, split_ref, suggest)
from ..fmi.variables import log_categories, variable_table
from .solver import SolverSpec, parse_interface, parse_solver
from .algorithm_spec import parse_step_ratio

# Allowed keys per table: key -> (python types, default). `...` marks a required key.
INSTANCE_KEYS = {"fmu": (str, ...), "parameters": (dict, {}), "logging": (list, []), "fmi_version": (int, None),
                 "inputs": (str, None), "interface": (str, None), "solver": (dict, None), "step_ratio": (int, None)}
FMI_VERSIONS = (2, 3)
CONNECTION_KEYS = {"from": (str, ...), "to": (str, ...)}
SWEEP_KEYS = {"parameters": (dict, ...), "mode": (str, "product"), "labels": (list, None)}
METRIC_KINDS = {
    "tracking": {"signal", "reference", "from_time"},
    "step": {"signal", "reference", "band", "rise_low", "rise_high"},
    "final_value": {"signal", "window", "target"},
    "value_at": {"signal", "time"},
}
METRIC_COMMON = {"kind", "name", "paper", "note", "bound"}
# The quantities each kind computes: a bound may name only these (study/metrics.py computes them).
METRIC_QUANTITIES = {"tracking": ("mean", "rms", "max"), "step": ("overshoot", "rise_time", "settling_time", "final_error"),
                     "final_value": ("value", "relative_error"), "value_at": ("value",)}
PLOT_KEYS = {"figure": (str, ""), "title": (str, ...), "series": (list, ...), "labels": (list, None),
             "display_unit": (str, None), "ylabel": (str, None), "normalize": (str, None),
             "subtract_ramp": ((int, float), None), "layout": (str, "overlay")}
PLOT_LAYOUTS = ("overlay", "panels")  # panels: a sweep's combinations (a run's series) one axes each
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class InstanceSpec:
    fmu: Path
    parameters: dict[str, Value] = field(default_factory=dict)
    fmu_ref: str = ""            # as written in the file ("VSJPlant" or "path/x.fmu")
    logging: list[str] = field(default_factory=list)
    fmi_version: int | None = None  # as written (`fmi_version = 3` picks our FMI 3.0 build); None = not given
    inputs: Path | None = None      # the input table (`inputs = "file.csv"`, resolved against the scenario file)
    input_table: Any = None         # its checked content (vsj_cosim.system.inputs.InputTable)
    interface: str = "CS"           # "CS" or "ME" (vsj_cosim.system.solver: the default and the checks)
    solver: SolverSpec | None = None  # a Model Exchange instance's integrator (None for CS)
    step_ratio: int = 1             # multi-rate: steps every step_ratio base steps (system/algorithm_spec.py)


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


@dataclass(frozen=True)
class IterateSpec:
    """[experiment.iterate]: each communication step is repeated, the FMUs' states restored, until no output
    closing an algebraic loop (vsj_cosim.master.loops) changes by more than tolerance * max(1, |value|) from one
    pass to the next (at most max_iterations passes); initialization too. Both stepping loops."""
    tolerance: float
    max_iterations: int


ITERATE_KEYS = {"tolerance": ((int, float), ...), "max_iterations": (int, 50)}


def parse_iterate(raw: Any, path: Path) -> IterateSpec:
    t = check_table(raw, ITERATE_KEYS, path, "experiment.iterate")
    tolerance = as_float(t["tolerance"], path, "experiment.iterate.tolerance")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ScenarioError(path, "experiment.iterate.tolerance", f"expected a positive finite number, got {tolerance:g}")
    if t["max_iterations"] < 1:
        raise ScenarioError(path, "experiment.iterate.max_iterations", f"expected at least 1, got {t['max_iterations']}")
    return IterateSpec(tolerance, t["max_iterations"])


@dataclass
class MetricSpec:
    kind: str
    name: str
    signal: str
    options: dict[str, Any]
    paper: dict[str, Value]
    note: str = ""
    bound: dict[str, float] = field(default_factory=dict)  # quantity -> the largest value that passes (SI)


@dataclass
class PlotSpec:
    title: str
    series: list[str]
    figure: str = ""
    labels: list[str] | None = None
    display_unit: str | None = None
    ylabel: str | None = None
    normalize: str | None = None          # a series: every curve as (y - r(t0)) / (r(end) - r(t0))
    subtract_ramp: float | None = None    # every curve minus subtract_ramp * (t - t0), SI units per second
    layout: str = "overlay"               # PLOT_LAYOUTS


def parse_instances(table: dict, path: Path) -> tuple[dict[str, InstanceSpec], Variables]:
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
        for key in ("fmu", "inputs"):
            if t[key] is not None and "\0" in t[key]:
                raise ScenarioError(path, f"{where}.{key}", f"the path {t[key]!r} contains a NUL character")
        version = t["fmi_version"]
        if version is not None and version not in FMI_VERSIONS:
            raise ScenarioError(path, f"{where}.fmi_version", f"expected 2 or 3, got {describe(version)}")
        if ref.endswith(".fmu"):
            try:
                fmu = fmus.resolve_fmu(ref, path)
                found = fmu.is_file()
            except OSError as exc:  # e.g. a name too long for the file system
                raise ScenarioError(path, f"{where}.fmu", f"cannot use the path: {exc.strerror}") from None
            if not found:
                raise ScenarioError(path, f"{where}.fmu", f"missing FMU: {fmu} does not exist")
        elif ref in own:
            fmu = fmus.own_fmu_path(ref, fmi_version=version or 2)
            if not fmu.is_file():  # building is an explicit step (fmus.build), never a side effect of parsing
                flag = " --fmi-version 3" if version == 3 else ""
                raise ScenarioError(path, f"{where}.fmu", f"FMU '{ref}' is not built yet: run `vsj-cosim build{flag} {ref}` "
                                    "(`vsj-cosim run` and `validate` build what a scenario needs first)")
        else:
            raise ScenarioError(path, f"{where}.fmu", f"missing FMU: '{ref}' is neither a path ending in .fmu nor one "
                                f"of this repository's FMUs ({', '.join(own) or 'none under fmu_src/'})")
        inputs = None
        if t["inputs"] is not None:
            try:
                inputs = Path(t["inputs"]) if Path(t["inputs"]).is_absolute() else (path.parent / t["inputs"]).resolve()
            except OSError as exc:
                raise ScenarioError(path, f"{where}.inputs", f"cannot use the path: {exc.strerror}") from None
        specs[name] = InstanceSpec(fmu=fmu, parameters=dict(t["parameters"]), fmu_ref=ref, logging=list(t["logging"]),
                                   fmi_version=version, inputs=inputs)
        specs[name].interface = t["interface"]  # checked against the FMU below, once it is read
        specs[name].solver = t["solver"]
        specs[name].step_ratio = parse_step_ratio(t["step_ratio"], path, where)
    variables: Variables = {}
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
        md = fmus.model_description(spec.fmu)
        spec.interface = parse_interface(spec.interface, md.coSimulation is not None, md.modelExchange is not None,
                                         int(md.fmiVersion[0]), spec.fmu, path, f"instances.{name}")
        spec.solver = parse_solver(spec.solver, spec.interface, path, f"instances.{name}")
        missing = fmus.missing_binary(spec.fmu, spec.interface)
        if missing:  # found here, not as fmpy's traceback when it is instantiated
            raise ScenarioError(path, f"instances.{name}.fmu", f"{spec.fmu.name}: {missing}")
        actual = next(iter(variables[name].values())).fmi_version if variables[name] else None
        if spec.fmi_version is not None and actual is not None and actual != spec.fmi_version:
            raise ScenarioError(path, f"instances.{name}.fmi_version", f"{spec.fmu.name} is an FMI {actual}.0 FMU, "
                                f"not FMI {spec.fmi_version}.0 (fmi_version picks a build of this repository's FMUs)")
        for key, value in spec.parameters.items():
            where = join_key(f"instances.{name}.parameters", key)
            if key not in variables[name]:
                raise ScenarioError(path, where, f"unknown variable '{key}' of instance '{name}' "
                                    f"({spec.fmu.name}){suggest(key, variables[name])}")
            spec.parameters[key] = check_value(variables[name][key], value, path, where)
        cats = set(log_categories(spec.fmu))
        for i, cat in enumerate(spec.logging):
            if not isinstance(cat, str) or cat not in cats:
                raise ScenarioError(path, f"instances.{name}.logging[{i}]",
                                    f"unknown log category {cat!r} (the FMU declares: {', '.join(sorted(cats)) or 'none'})")
    return specs, variables


def parse_connections(items: list, path: Path, variables: Variables) -> list[Connection]:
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
        if s.type == "Binary" or d.type == "Binary":
            raise ScenarioError(path, where, f"bad connection {ends}: Binary variables cannot be connected")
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


def read_inputs(instances: dict[str, InstanceSpec], connections: list[Connection], variables: Variables) -> None:
    """Each instance's input table, checked against its variables and the connections (ScenarioError naming the
    CSV file, row and column)."""
    from .inputs import read_input_table  # noqa: PLC0415 - only scenarios with tables need it

    for name, spec in instances.items():
        if spec.inputs is not None:
            driven = {c.dst_variable for c in connections if c.dst_instance == name}
            spec.input_table = read_input_table(spec.inputs, name, variables[name], driven)


def parse_sweep(table: dict, path: Path, variables: Variables
                ) -> tuple[dict[str, list[Value]], str, list[str] | None]:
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


def parse_metric(raw: Any, path: Path, where: str, variables: Variables) -> MetricSpec:
    if not isinstance(raw, dict):
        raise ScenarioError(path, where, f"expected a table, got {describe(raw)}")
    kind = raw.get("kind")
    if not isinstance(kind, str) or kind not in METRIC_KINDS:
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
        else:
            value = as_float(value, path, f"{where}.{key}")
            if not math.isfinite(value):
                raise ScenarioError(path, f"{where}.{key}", f"expected a finite number, got {value}")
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
    bound = raw.get("bound", {})
    if not isinstance(bound, dict):
        raise ScenarioError(path, f"{where}.bound", f"expected a table quantity = largest value, got {describe(bound)}")
    for q, v in bound.items():
        if q not in METRIC_QUANTITIES[kind]:
            raise ScenarioError(path, f"{where}.bound.{q}", f"a {kind} metric has no quantity {q!r} (it has "
                                f"{', '.join(METRIC_QUANTITIES[kind])})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(path, f"{where}.bound.{q}", f"expected a finite number (SI units), got {describe(v)}")
    return MetricSpec(kind=kind, name=name, signal=raw["signal"], options=options, paper=dict(paper), note=note,
                      bound={q: float(v) for q, v in bound.items()})


def check_metric_times(metrics: list[MetricSpec], start: float, stop: float, path: Path) -> None:
    """Metric options against the run: times inside it, a rise between its two fractions, a positive band."""
    for i, m in enumerate(metrics):
        o, where = m.options, f"metrics[{i}]"
        for key in ("time", "from_time"):
            if key in o and not start <= o[key] <= stop:
                raise ScenarioError(path, f"{where}.{key}", f"{o[key]:g} s is outside the run ({start:g} s .. {stop:g} s)")
        if "window" in o and not o["window"] >= 0:  # longer than the run: the whole run
            raise ScenarioError(path, f"{where}.window", f"expected a duration >= 0 s, got {o['window']:g} s")
        if m.kind == "step":
            low, high = o.get("rise_low", 0.1), o.get("rise_high", 0.9)
            if not 0 <= low < high <= 1:
                raise ScenarioError(path, f"{where}.rise_low", f"the rise is measured from rise_low to rise_high, "
                                    f"0 <= rise_low < rise_high <= 1; got {low:g} and {high:g}")
            if "band" in o and not o["band"] > 0:
                raise ScenarioError(path, f"{where}.band", f"expected a positive fraction, got {o['band']:g}")


def parse_plot(raw: Any, path: Path, where: str, variables: Variables) -> PlotSpec:
    t = check_table(raw, PLOT_KEYS, path, where)
    for i, ref in enumerate(t["series"]):
        split_ref(ref, path, f"{where}.series[{i}]", variables)
    if t["labels"] is not None and len(t["labels"]) != len(t["series"]):
        raise ScenarioError(path, f"{where}.labels", "needs one label per series")
    from ..units import DISPLAY_UNITS
    if t["display_unit"] is not None and t["display_unit"] not in DISPLAY_UNITS:
        raise ScenarioError(path, f"{where}.display_unit", f"unknown display unit '{t['display_unit']}' "
                            f"(known: {', '.join(DISPLAY_UNITS)})")
    if t["normalize"] is not None and t["normalize"] not in t["series"]:
        raise ScenarioError(path, f"{where}.normalize", f"'{t['normalize']}' must be one of the series "
                            f"({', '.join(t['series'])}): the curves are normalised to its step")
    if t["labels"] is not None and not all(isinstance(x, str) for x in t["labels"]):
        raise ScenarioError(path, f"{where}.labels", "expected an array of strings")
    if t["layout"] not in PLOT_LAYOUTS:
        raise ScenarioError(path, f"{where}.layout", f"expected one of {', '.join(PLOT_LAYOUTS)}, got {t['layout']!r}")
    ramp = t["subtract_ramp"]
    if ramp is not None:
        ramp = as_float(ramp, path, f"{where}.subtract_ramp")
    if ramp is not None and (not math.isfinite(ramp) or t["normalize"] is not None):
        raise ScenarioError(path, f"{where}.subtract_ramp", "expected a finite number, and not together with normalize")
    return PlotSpec(title=t["title"], series=list(t["series"]), figure=t["figure"], labels=t["labels"],
                    display_unit=t["display_unit"], ylabel=t["ylabel"], normalize=t["normalize"],
                    subtract_ramp=None if ramp is None else float(ramp), layout=t["layout"])


def parse_record(items: list | None, path: Path, variables: Variables) -> list[str]:
    if items is None:  # default: every output of every instance (Binary ones excepted)
        return [f"{i}.{v}" for i, table in variables.items() for v, info in table.items()
                if info.causality == "output" and info.type != "Binary"]
    out: list[str] = []
    for i, ref in enumerate(items):
        where = f"record[{i}]"
        if isinstance(ref, str) and ref.endswith(".*"):
            inst = ref[:-2]
            if inst not in variables:
                raise ScenarioError(path, where, f"unknown instance '{inst}' in '{ref}'")
            out += [f"{inst}.{v}" for v, info in variables[inst].items()
                    if info.causality == "output" and info.type != "Binary"]
            continue
        inst, var = split_ref(ref, path, where, variables)
        if variables[inst][var].type == "Binary":
            raise ScenarioError(path, where, f"'{ref}' is a Binary variable; Binary values are not recorded")
        out.append(ref)
    return list(dict.fromkeys(out))
