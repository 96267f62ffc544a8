"""What `vsj-cosim tune` varies, minimizes and constrains: the command-line texts parsed and checked
against the loaded scenarios.

    --vary inst.var=LO:HI[:log]                     a Real parameter (or input start value) within bounds
    --objective [W*][SCENARIO:]METRIC.QUANTITY      a term of the objective, repeatable
    --constraint "[SCENARIO:]METRIC.QUANTITY<=BOUND"   (also >=, <, >), repeatable
    --robust [worst|mean|pNN]                       the objective over an uncertainty set (the cases below)
    --case NAME:INST.VAR=V[,INST.VAR=V...]          a named corner case of that set, repeatable

METRIC is the `name` of a [[metrics]] entry of the scenario, or its `kind` (tracking, step, final_value,
value_at) when the scenario has exactly one metric of that kind; QUANTITY is one of the values that kind
computes (vsj_cosim.study.metrics). Without SCENARIO (a scenario's `name`), a term applies to every
scenario that has the metric. Every error is a ScenarioError (exit status 2) naming the option.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import ScenarioError
from ..system.checks import Value, check_value, suggest
from ..system.scenario import MetricSpec, Scenario

# The values each metric kind computes (vsj_cosim.study.metrics.evaluate) and short aliases.
QUANTITIES = {
    "tracking": ("mean", "rms", "max"),
    "step": ("overshoot", "rise_time", "settling_time", "final_error", "step_size", "step_time"),
    "final_value": ("value", "spread", "relative_error"),
    "value_at": ("value",),
}
ALIASES = {"rise": "rise_time", "settling": "settling_time"}
OPERATORS = ("<=", ">=", "<", ">")
_CONSTRAINT_RE = re.compile(r"^(?P<ref>.+?)\s*(?P<op><=|>=|<|>)\s*(?P<bound>[^<>=]+)$")


@dataclass(frozen=True)
class Param:
    """One varied value: instance `inst`, variable `var`, searched on [lo, hi] (on log(x) if `log`)."""
    inst: str
    var: str
    lo: float
    hi: float
    log: bool = False

    @property
    def key(self) -> str:
        return f"{self.inst}.{self.var}"

    def from_unit(self, u: float) -> float:
        """The optimizers search the unit cube: u in [0, 1] -> x in [lo, hi] (geometric if log)."""
        u = min(1.0, max(0.0, float(u)))
        if self.log:
            return math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)

    def to_unit(self, x: float) -> float:
        if self.log:
            return (math.log(x) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (x - self.lo) / (self.hi - self.lo)


@dataclass(frozen=True)
class MetricRef:
    """A metric value of one scenario: scenarios[scenario].metrics[index].values[quantity]."""
    scenario: int
    index: int
    quantity: str
    label: str          # "rated_sine:stiffness tracking.mean", for reports and history columns


@dataclass(frozen=True)
class Term:
    weight: float
    ref: MetricRef


@dataclass(frozen=True)
class Constraint:
    ref: MetricRef
    op: str
    bound: float

    @property
    def label(self) -> str:
        return f"{self.ref.label}{self.op}{self.bound:g}"

    def violation(self, value: float) -> float:
        """0 when met; else how far beyond the bound, relative to |bound| (absolute if the bound is 0).
        A value that could not be computed (NaN) counts as a violation of 1."""
        if value != value:
            return 1.0
        scale = abs(self.bound) or 1.0
        excess = value - self.bound if self.op in ("<=", "<") else self.bound - value
        if self.op in ("<", ">") and excess == 0.0:
            return 1e-12  # strictly beyond: equality is not feasible, but barely
        return max(0.0, excess) / scale


def _error(option: str, text: str, message: str) -> ScenarioError:
    return ScenarioError(None, f"{option} {text}", message)


def _number(text: str, option: str, item: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _error(option, item, f"{what} {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise _error(option, item, f"{what} {text.strip()!r} is not a finite number")
    return value


def parse_vary(item: str, scenarios: list[Scenario], option: str = "--vary") -> Param:
    """`inst.var=LO:HI[:log]`, checked against every scenario that has the instance; errors name `option`
    (`vsj-cosim fit --estimate` takes the same form)."""
    verb = "tuned" if option == "--vary" else "estimated"
    key, sep, rng = item.partition("=")
    key = key.strip()
    if not sep or "." not in key:
        raise _error(option, item, "expected inst.var=LO:HI or inst.var=LO:HI:log")
    inst, var = key.split(".", 1)
    parts = [p.strip() for p in rng.split(":")]
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise _error(option, item, "expected bounds LO:HI or LO:HI:log")
    lo = _number(parts[0], option, item, "lower bound")
    hi = _number(parts[1], option, item, "upper bound")
    log = len(parts) == 3
    if not lo < hi:
        raise _error(option, item, f"the lower bound {lo:g} must be below the upper bound {hi:g}")
    if log and lo <= 0:
        raise _error(option, item, f"a log scale needs a positive lower bound, got {lo:g}")
    having = [sc for sc in scenarios if inst in sc.system.instances]
    if not having:
        names = sorted({n for sc in scenarios for n in sc.system.instances})
        raise _error(option, item, f"unknown instance '{inst}' (instances: {', '.join(names)})")
    for sc in having:
        table = sc.system.variables[inst]
        info = table.get(var)
        if info is None:
            raise _error(option, item, f"instance '{inst}' ({sc.system.instances[inst].fmu.name}) has no variable "
                         f"'{var}'{suggest(var, table) or _similar(var, table)}")
        if info.causality not in ("parameter", "input") or info.variability == "constant":
            raise _error(option, item, f"'{inst}.{var}' is {info.variability} {info.causality}; only parameters "
                         f"and input start values can be {verb}")
        if info.type != "Real":
            raise _error(option, item, f"'{inst}.{var}' is {info.type}; only Real variables can be {verb}")
        unit = f" {info.unit}" if info.unit else ""
        if info.min is not None and lo < info.min:
            raise _error(option, item, f"the lower bound {lo:g}{unit} is below the minimum {info.min:g}{unit} "
                         f"that {sc.system.instances[inst].fmu.name} declares for '{var}'")
        if info.max is not None and hi > info.max:
            raise _error(option, item, f"the upper bound {hi:g}{unit} is above the maximum {info.max:g}{unit} "
                         f"that {sc.system.instances[inst].fmu.name} declares for '{var}'")
    return Param(inst, var, lo, hi, log)


def _similar(var: str, table: dict) -> str:
    """Names that contain the given one (difflib misses `Kp` -> `pid.Kp`)."""
    low = var.lower()
    hits = [n for n in table if low in n.lower()][:5]
    return f" (did you mean {', '.join(hits)}?)" if hits else ""


def _find_metric(sc: Scenario, name: str) -> int | None:
    exact = [i for i, m in enumerate(sc.study.metrics) if m.name == name]
    if exact:
        return exact[0]
    kind = [i for i, m in enumerate(sc.study.metrics) if m.kind == name]
    return kind[0] if len(kind) == 1 else None


def _metric_names(sc: Scenario) -> str:
    return "; ".join(f"'{m.name}' ({m.kind})" for m in sc.study.metrics) or "none"


def resolve_refs(text: str, scenarios: list[Scenario], option: str, item: str) -> list[MetricRef]:
    """`[SCENARIO:]METRIC.QUANTITY` -> one MetricRef per scenario that has the metric."""
    text = text.strip()
    scen_name, sep, rest = text.partition(":")
    if not sep or not scen_name or not any(sc.name == scen_name for sc in scenarios):
        scen_name, rest = "", text  # a colon inside a metric name, or no scenario prefix
    name, dot, quantity = rest.rpartition(".")
    if not dot or not name or not quantity:
        raise _error(option, item, "expected [SCENARIO:]METRIC.QUANTITY, e.g. tracking.mean or step.overshoot")
    quantity = ALIASES.get(quantity, quantity)
    pool = [(i, sc) for i, sc in enumerate(scenarios) if not scen_name or sc.name == scen_name]
    refs = []
    for i, sc in pool:
        k = _find_metric(sc, name)
        if k is None:
            continue
        m: MetricSpec = sc.study.metrics[k]
        allowed = QUANTITIES.get(m.kind, ())
        if quantity not in allowed:
            raise _error(option, item, f"metric '{m.name}' ({m.kind}) of scenario '{sc.name}' has no quantity "
                         f"'{quantity}' (it computes: {', '.join(allowed)})")
        if quantity == "relative_error" and "target" not in m.options:
            raise _error(option, item, f"metric '{m.name}' of scenario '{sc.name}' has no target, so no "
                         "relative_error")
        prefix = f"{sc.name}:" if len(scenarios) > 1 else ""
        refs.append(MetricRef(i, k, quantity, f"{prefix}{m.name}.{quantity}"))
    if not refs:
        known = " | ".join(f"{sc.name}: {_metric_names(sc)}" for _i, sc in pool)
        raise _error(option, item, f"unknown metric '{name}' (metrics by name or unique kind: {known})")
    return refs


def parse_objective(item: str, scenarios: list[Scenario]) -> list[Term]:
    weight, star, rest = item.partition("*")
    if star and re.fullmatch(r"\s*[-+0-9.eE]+\s*", weight):
        w = _number(weight, "--objective", item, "weight")
        if w <= 0:
            raise _error("--objective", item, f"the weight must be positive, got {w:g}")
    else:
        w, rest = 1.0, item
    return [Term(w, ref) for ref in resolve_refs(rest, scenarios, "--objective", item)]


def parse_constraint(item: str, scenarios: list[Scenario]) -> list[Constraint]:
    m = _CONSTRAINT_RE.match(item.strip())
    if not m:
        raise _error("--constraint", item, "expected [SCENARIO:]METRIC.QUANTITY<=BOUND (or >=, <, >), "
                     "e.g. step.overshoot<=0.103")
    bound = _number(m["bound"], "--constraint", item, "bound")
    return [Constraint(ref, m["op"], bound) for ref in resolve_refs(m["ref"], scenarios, "--constraint", item)]


def parse_start(item: str, params: list[Param]) -> tuple[Param, float]:
    """`--start inst.var=VALUE`: the start point of one varied parameter (default: the scenario's value)."""
    key, sep, text = item.partition("=")
    match = [p for p in params if p.key == key.strip()]
    if not sep or not match:
        raise _error("--start", item, f"expected inst.var=VALUE for a varied parameter "
                     f"({', '.join(p.key for p in params)})")
    value = _number(text, "--start", item, "value")
    p = match[0]
    if not p.lo <= value <= p.hi:
        raise _error("--start", item, f"{value:g} lies outside the bounds [{p.lo:g}, {p.hi:g}] of {p.key}")
    return p, value


# ------------------------------------------------------------------------------- robust tuning

ROBUST = ("worst", "mean", "pNN")
_PERCENTILE_RE = re.compile(r"^p(?P<q>[0-9]+(\.[0-9]*)?)$")


@dataclass(frozen=True)
class Case:
    """One member of the uncertainty set: the values it sets, per scenario index ("inst.var" -> value)."""
    name: str
    values: dict[int, dict[str, Value]] = field(default_factory=dict)

    def flat(self) -> dict[str, Value]:
        """"inst.var" -> value over the scenarios (history.json; a value set in several scenarios once)."""
        out: dict[str, Value] = {}
        for values in self.values.values():
            out.update(values)
        return out


def parse_robust(text: str) -> str:
    """worst | mean | pNN (0 < NN <= 100, e.g. p95 or p97.5)."""
    text = text.strip()
    m = _PERCENTILE_RE.match(text)
    if text in ("worst", "mean") or (m and 0 < float(m["q"]) <= 100):
        return text
    raise _error("--robust", text, "expected worst, mean or pNN with 0 < NN <= 100 (e.g. p95)")


def robust_value(values: list[float], how: str, upper: bool = True) -> float:
    """The values of the cases combined: worst (the largest; the smallest when upper is False: the worst side
    of a >= constraint), mean, or the pNN percentile (numpy's linear interpolation; p(100 - NN) when upper is
    False). Any NaN (a failed case) gives NaN."""
    if not values or any(v != v for v in values):
        return float("nan")
    if how == "mean":
        return math.fsum(values) / len(values)
    if how == "worst":
        return max(values) if upper else min(values)
    q = float(how[1:])
    return float(np.percentile(values, q if upper else 100.0 - q))


def parse_case(item: str, scenarios: list[Scenario]) -> Case:
    """`NAME:INST.VAR=V,INST.VAR=V`: a named corner case; each value set in every scenario that has the
    instance and checked like a parameter value (type, Enumeration item names, min/max). `NAME:` alone is
    the nominal joint."""
    name, sep, rest = item.partition(":")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z0-9_.+-]+", name or "-") or not name:
        raise _error("--case", item, "expected NAME:INST.VAR=VALUE[,INST.VAR=VALUE...] (NAME: letters, digits, "
                     "_ . + -)")
    from ..system.scenario import parse_value  # noqa: PLC0415 - TOML syntax, as --set

    values: dict[int, dict[str, Value]] = {}
    for part in [p for p in rest.split(",") if p.strip()]:
        key, eq, text = part.partition("=")
        key = key.strip()
        if not eq or "." not in key:
            raise _error("--case", item, f"expected INST.VAR=VALUE, got {part.strip()!r}")
        inst, var = key.split(".", 1)
        having = [(i, sc) for i, sc in enumerate(scenarios) if inst in sc.system.instances]
        if not having:
            names = sorted({n for sc in scenarios for n in sc.system.instances})
            raise _error("--case", item, f"unknown instance '{inst}' (instances: {', '.join(names)})")
        for i, sc in having:
            table = sc.system.variables[inst]
            if var not in table:
                raise _error("--case", item, f"instance '{inst}' has no variable '{var}'"
                             f"{suggest(var, table) or _similar(var, table)}")
            try:
                value = check_value(table[var], parse_value(text.strip()), sc.path, key)
            except ScenarioError as exc:
                raise _error("--case", item, f"{key}: {exc.message}") from None
            values.setdefault(i, {})[key] = value
    return Case(name, values)
