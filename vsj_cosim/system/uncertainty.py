"""The [uncertainty] section of a scenario: per parameter (or input start value) the distribution the
evidence leaves for it, checked against the FMU's model description and resolved to absolute values.

    [uncertainty]
    "plant.clamp.f" = { dist = "uniform", rel = 0.3, note = "why this spread" }
    "plant.adjMotor.J" = { dist = "lognormal", sigma = 0.35 }
    "plant.adjMotor.ratingAt" = { dist = "choice", values = ["motorShaft", "gearboxOutput"], weights = [2, 1] }

A relative spread is taken about the nominal value: the scenario's own value of the parameter (after
--set overrides), else the FMU's start value. `vsj-cosim run --monte-carlo N` samples the section
(vsj_cosim.study.montecarlo); a plain run ignores it and runs the nominal values. docs/scenarios.md,
"[uncertainty]", documents every key. Each error is a ScenarioError naming the file and the key path.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..fmi.variables import VariableInfo
from .checks import Value, Variables, article, as_float, check_value, describe, join_key, split_ref

# The keys of each distribution besides `dist` and `note`; the comments give the alternatives.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "uniform": ("lo", "hi", "rel"),              # lo and hi, or rel: nominal * (1 -+ rel)
    "normal": ("mean", "std", "rel_std"),        # mean (default: nominal), and std or rel_std (std / |mean|)
    "lognormal": ("median", "sigma", "rel_std"),  # median (default: nominal), and sigma (of ln x) or rel_std
    "choice": ("values", "weights"),             # discrete values, weights (default: equal)
}
CONTINUOUS = ("uniform", "normal", "lognormal")
COMMON_KEYS = ("dist", "note")
# A normal or lognormal must put its samples inside the variable's [min, max] out to this many standard
# deviations (of x, or of ln x): beyond it lies a fraction 2e-9 of the samples, so a draw outside the range
# (which the run then refuses, recording the sample as failed) is a one-in-500-million event.
TAIL_SIGMAS = 6.0


@dataclass(frozen=True)
class Uncertain:
    """One uncertain value, its spread resolved to absolute numbers (the relative forms are gone)."""
    key: str                 # "inst.var"
    dist: str                # uniform | normal | lognormal | choice
    nominal: Value | None    # the value a plain run uses (the scenario's or the FMU's start value)
    lo: float = math.nan     # uniform
    hi: float = math.nan
    mean: float = math.nan   # normal
    std: float = math.nan
    median: float = math.nan  # lognormal: x = median * exp(sigma z), z standard normal
    sigma: float = math.nan
    values: tuple[Value, ...] = ()      # choice (Enumeration items as their integers)
    weights: tuple[float, ...] = ()     # choice, normalised to sum 1
    note: str = ""
    labels: tuple[str, ...] = field(default=(), compare=False)  # choice: the values as written (item names)
    nominal_text: str = field(default="", compare=False)  # the nominal as a reader knows it (an item's name)

    @property
    def inst(self) -> str:
        return self.key.split(".", 1)[0]

    @property
    def var(self) -> str:
        return self.key.split(".", 1)[1]

    def parameters(self) -> dict[str, Any]:
        """The resolved distribution as a table (montecarlo.json, scenario.resolved.toml): loading it back
        gives the same distribution, whatever nominal value the file then holds."""
        if self.dist == "uniform":
            spread: dict[str, Any] = {"lo": self.lo, "hi": self.hi}
        elif self.dist == "normal":
            spread = {"mean": self.mean, "std": self.std}
        elif self.dist == "lognormal":
            spread = {"median": self.median, "sigma": self.sigma}
        else:
            spread = {"values": list(self.labels or self.values), "weights": list(self.weights)}
        return {"dist": self.dist, **spread, **({"note": self.note} if self.note else {})}

    def expected_mean(self) -> float:
        """The mean of the distribution (choice: of the values as numbers)."""
        if self.dist == "uniform":
            return 0.5 * (self.lo + self.hi)
        if self.dist == "normal":
            return self.mean
        if self.dist == "lognormal":
            return self.median * math.exp(0.5 * self.sigma ** 2)
        return math.fsum(float(v) * w for v, w in zip(self.values, self.weights))

    def expected_std(self) -> float:
        if self.dist == "uniform":
            return (self.hi - self.lo) / math.sqrt(12.0)
        if self.dist == "normal":
            return self.std
        if self.dist == "lognormal":
            return self.expected_mean() * math.sqrt(math.expm1(self.sigma ** 2))
        m = self.expected_mean()
        return math.sqrt(math.fsum(w * (float(v) - m) ** 2 for v, w in zip(self.values, self.weights)))


def parse_uncertainty(table: Any, path: Path, variables: Variables, parameters: dict[str, dict[str, Value]]
                      ) -> dict[str, Uncertain]:
    """The [uncertainty] section: "inst.var" -> Uncertain. parameters: instance -> the scenario's values
    (the nominal values the relative spreads are taken about)."""
    if not isinstance(table, dict):
        raise ScenarioError(path, "uncertainty", f"expected a table of \"instance.variable\" = {{ dist = ... }}, "
                            f"got {describe(table)}")
    if not table:
        raise ScenarioError(path, "uncertainty", "lists no parameter (give \"instance.variable\" = { dist = ... } "
                            "entries, or leave the section out)")
    out: dict[str, Uncertain] = {}
    for key, raw in table.items():
        where = join_key("uncertainty", key)
        inst, var = split_ref(key, path, where, variables)
        info = variables[inst][var]
        if info.causality not in ("parameter", "input") or info.variability == "constant":
            raise ScenarioError(path, where, f"'{key}' is {article(info.causality)} {info.variability} "
                                f"{info.causality}; only parameters and input start values can be uncertain")
        nominal = parameters.get(inst, {}).get(var, info.start)
        entry = _parse_entry(raw, key, info, nominal, path, where)
        names = {value: item for item, value in info.items}
        shown = names.get(nominal, repr(nominal)) if info.type == "Enumeration" else repr(nominal)
        out[key] = dataclasses.replace(entry, nominal_text=shown)
    return out


def _parse_entry(raw: Any, key: str, info: VariableInfo, nominal: Value | None, path: Path, where: str
                 ) -> Uncertain:
    if not isinstance(raw, dict):
        raise ScenarioError(path, where, f"expected a table such as {{ dist = \"uniform\", rel = 0.1 }}, "
                            f"got {describe(raw)}")
    dist = raw.get("dist")
    if not isinstance(dist, str) or dist not in DISTRIBUTIONS:
        raise ScenarioError(path, f"{where}.dist", f"expected one of {', '.join(DISTRIBUTIONS)}, got "
                            f"{describe(dist) if dist is not None else 'nothing (the key is missing)'}")
    allowed = COMMON_KEYS + DISTRIBUTIONS[dist]
    for k in raw:
        if k not in allowed:
            raise ScenarioError(path, f"{where}.{k}", f"unknown key for a '{dist}' distribution (allowed: "
                                f"{', '.join(allowed)})")
    note = raw.get("note", "")
    if not isinstance(note, str):
        raise ScenarioError(path, f"{where}.note", f"expected a string, got {describe(note)}")
    if dist == "choice":
        return _choice(raw, key, info, nominal, note, path, where)
    if info.type not in ("Real", "Float64", "Float32"):
        raise ScenarioError(path, f"{where}.dist", f"'{key}' is {info.type}: a continuous distribution needs a "
                            f"Real variable; give its possible values with dist = \"choice\", values = [...]")
    numbers = {k: _positive_or_number(raw[k], k, path, f"{where}.{k}") for k in DISTRIBUTIONS[dist] if k in raw}
    base = _nominal_number(nominal)
    if dist == "uniform":
        lo, hi = _uniform(numbers, key, base, path, where)
        for name, v in (("lo", lo), ("hi", hi)):
            check_value(info, v, path, f"{where}.{name}" if name in numbers else f"{where}.rel")
        return Uncertain(key, dist, nominal, lo=lo, hi=hi, note=note)
    if dist == "normal":
        mean = numbers.get("mean", base)
        if mean is None:
            raise ScenarioError(path, f"{where}.mean", f"'{key}' has no nominal value: give mean")
        std = _one_spread(numbers, "std", "rel_std", path, where)
        if "rel_std" in numbers:
            if mean == 0:
                raise ScenarioError(path, f"{where}.rel_std", "a relative spread needs a nonzero mean; give std")
            std = numbers["rel_std"] * abs(mean)
        check_value(info, mean, path, f"{where}.mean" if "mean" in numbers else where)
        _check_tails(info, mean - TAIL_SIGMAS * std, mean + TAIL_SIGMAS * std, "normal", path, where)
        return Uncertain(key, dist, nominal, mean=mean, std=std, note=note)
    median = numbers.get("median", base)
    if median is None or not median > 0:
        shown = "no nominal value" if median is None else f"the median {median:g}"
        raise ScenarioError(path, f"{where}.median", f"a lognormal needs a positive median; '{key}' has {shown}"
                            + (" (give median)" if "median" not in numbers else ""))
    sigma = _one_spread(numbers, "sigma", "rel_std", path, where)
    if "rel_std" in numbers:  # the coefficient of variation std/mean of x: sigma^2 = ln(1 + rel_std^2)
        r = numbers["rel_std"]
        sigma = math.sqrt(math.log1p(r * r) if r < 1e150 else 2 * math.log(r))  # r * r would overflow beyond
    check_value(info, median, path, f"{where}.median" if "median" in numbers else where)
    _check_tails(info, _exp(math.log(median) - TAIL_SIGMAS * sigma), _exp(math.log(median) + TAIL_SIGMAS * sigma),
                 "lognormal", path, where)
    return Uncertain(key, dist, nominal, median=median, sigma=sigma, note=note)


def _exp(x: float) -> float:
    """exp(x), 0 or inf where it under- or overflows (a spread as wide as sigma = 200 is refused, not a crash)."""
    return 0.0 if x < -745.0 else math.inf if x > 709.0 else math.exp(x)


def _positive_or_number(value: Any, name: str, path: Path, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(path, where, f"expected a number, got {describe(value)}")
    number = as_float(value, path, where)
    if not math.isfinite(number):
        raise ScenarioError(path, where, f"expected a finite number, got {number}")
    if name in ("rel", "std", "rel_std", "sigma") and not number > 0:
        raise ScenarioError(path, where, f"expected a spread > 0, got {number:g}")
    return number


def _nominal_number(nominal: Value | None) -> float | None:
    if nominal is None or isinstance(nominal, (bool, str)):
        return None
    return float(nominal)


def _uniform(numbers: dict[str, float], key: str, base: float | None, path: Path, where: str) -> tuple[float, float]:
    has_bounds = [k for k in ("lo", "hi") if k in numbers]
    if "rel" in numbers:
        if has_bounds:
            raise ScenarioError(path, f"{where}.rel", "give either lo and hi or rel, not both")
        if not base:
            raise ScenarioError(path, f"{where}.rel", f"a relative spread needs a nonzero nominal value; '{key}' "
                                f"has {'none' if base is None else base!r}: give lo and hi")
        a, b = base * (1 - numbers["rel"]), base * (1 + numbers["rel"])
        return min(a, b), max(a, b)
    if len(has_bounds) != 2:
        missing = "hi" if "lo" in numbers else "lo"
        raise ScenarioError(path, f"{where}.{missing}", "a uniform needs lo and hi, or rel (a fraction of the "
                            "nominal value)")
    if not numbers["lo"] < numbers["hi"]:
        raise ScenarioError(path, f"{where}.hi", f"hi {numbers['hi']:g} must be above lo {numbers['lo']:g}")
    return numbers["lo"], numbers["hi"]


def _one_spread(numbers: dict[str, float], absolute: str, relative: str, path: Path, where: str) -> float:
    given = [k for k in (absolute, relative) if k in numbers]
    if len(given) != 1:
        raise ScenarioError(path, f"{where}.{absolute}", f"give exactly one of {absolute} and {relative}"
                            + (" (both are given)" if len(given) == 2 else ""))
    return numbers.get(absolute, math.nan)


def _check_tails(info: VariableInfo, low: float, high: float, dist: str, path: Path, where: str) -> None:
    unit = f" {info.unit}" if info.unit else ""
    for bound, value, side in ((info.min, low, "below the minimum"), (info.max, high, "above the maximum")):
        if bound is not None and (value < bound if side.startswith("below") else value > bound):
            raise ScenarioError(path, where, f"the {dist} reaches {value:.6g}{unit} at {TAIL_SIGMAS:g} standard "
                                f"deviations, {side} {bound:g}{unit} of '{info.name}': narrow the spread, or use a "
                                "distribution that stays in range (uniform; lognormal for a positive value)")


def _choice(raw: dict, key: str, info: VariableInfo, nominal: Value | None, note: str, path: Path, where: str
            ) -> Uncertain:
    values = raw.get("values")
    if not isinstance(values, list) or not values:
        raise ScenarioError(path, f"{where}.values", f"expected a non-empty array of values of '{key}', got "
                            f"{describe(values) if values is not None else 'nothing (the key is missing)'}")
    checked = tuple(check_value(info, v, path, f"{where}.values[{i}]") for i, v in enumerate(values))
    if len(set(checked)) != len(checked):
        raise ScenarioError(path, f"{where}.values", "lists a value twice (give it a larger weight instead)")
    weights = raw.get("weights", [1.0] * len(values))
    if not isinstance(weights, list) or len(weights) != len(values):
        raise ScenarioError(path, f"{where}.weights", f"expected an array of {len(values)} numbers, one per value")
    w = []
    for i, x in enumerate(weights):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)) or x < 0:
            raise ScenarioError(path, f"{where}.weights[{i}]", f"expected a number >= 0, got {describe(x)}")
        w.append(float(x))
    if not max(w) > 0:
        raise ScenarioError(path, f"{where}.weights", "the weights must not all be 0")
    w = [x / max(w) for x in w]  # scaled first: a sum of weights near 1e308 would overflow
    total = math.fsum(w)
    names = {value: item for item, value in info.items}  # an Enumeration's values by item name, as written
    labels = tuple(names.get(v, str(v)) for v in checked) if info.type == "Enumeration" else ()
    return Uncertain(key, "choice", nominal, values=checked, weights=tuple(x / total for x in w), note=note,
                     labels=labels)


def check_against_sweep(uncertainty: dict[str, Uncertain], sweep: dict[str, list[Value]], path: Path) -> None:
    for key in uncertainty:
        if key in sweep:
            raise ScenarioError(path, join_key("uncertainty", key), f"'{key}' is also swept ([sweep]); a value is "
                                "either swept or uncertain")
