"""Checks shared by the scenario sections: table keys and types, "inst.var" references, values against a
variable's type and min/max, the time grid, sampled FMUs. Each raises ScenarioError naming file and key path."""
from __future__ import annotations

import copy
import difflib
import math
from pathlib import Path
from typing import Any

from ..fmi import fmus
from ..errors import ScenarioError
from ..fmi.types import NUMERIC, base_type
from ..fmi.variables import VariableInfo

Value = float | int | bool | str
Variables = dict[str, dict[str, VariableInfo]]  # instance -> variable name -> its description


def type_name(types) -> str:
    names = {str: "a string", dict: "a table", list: "an array", int: "a number", float: "a number",
             bool: "true or false"}
    if isinstance(types, tuple):
        return " or ".join(sorted({names[t] for t in types}))
    return names[types]


def check_table(data: Any, spec: dict, path: Path, where: str) -> dict:
    """Unknown keys, missing required keys and wrong types; returns the table with defaults filled."""
    if not isinstance(data, dict):
        raise ScenarioError(path, where, f"expected a table, got {describe(data)}")
    for key in data:
        if key not in spec:
            raise ScenarioError(path, join_key(where, key), f"unknown key (allowed: {', '.join(spec)})")
    out = {}
    for key, (types, default) in spec.items():
        if key not in data:
            if default is ...:
                raise ScenarioError(path, join_key(where, key), "required key is missing")
            out[key] = copy.deepcopy(default)
            continue
        value = data[key]
        wants_bool = types is bool or (isinstance(types, tuple) and bool in types)
        if isinstance(value, bool) != wants_bool or not isinstance(value, types):
            raise ScenarioError(path, join_key(where, key), f"expected {type_name(types)}, got {describe(value)}")
        out[key] = value
    return out


def join_key(where: str, key: str) -> str:
    key = f'"{key}"' if "." in key else key
    return f"{where}.{key}" if where else key


def describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def split_ref(ref: Any, path: Path, where: str, variables: Variables) -> tuple[str, str]:
    if not isinstance(ref, str) or "." not in ref:
        raise ScenarioError(path, where, f"expected \"instance.variable\", got {describe(ref)}")
    inst, var = ref.split(".", 1)
    if inst not in variables:
        raise ScenarioError(path, where, f"unknown instance '{inst}' in '{ref}' (instances: {', '.join(variables)})")
    if var not in variables[inst]:
        raise ScenarioError(path, where, f"unknown variable '{var}' in '{ref}': instance '{inst}' has no such "
                            f"variable{suggest(var, variables[inst])}")
    return inst, var


def suggest(var: str, table: dict) -> str:
    """Names like `var`: the same name in another case first (plant.k -> K: difflib finds no match for one
    letter), then difflib's closest, compared without case."""
    names = list(table)
    same = [n for n in names if n.lower() == var.lower()]
    lowered: dict[str, list[str]] = {}
    for n in names:
        lowered.setdefault(n.lower(), []).append(n)
    close = [n for low in difflib.get_close_matches(var.lower(), list(lowered), n=3) for n in lowered[low]]
    hits = list(dict.fromkeys(same + close))[:3]
    return f" (did you mean {', '.join(hits)}?)" if hits else ""


# The range of each integer type (an int outside it would overflow the C call that sets it).
INT_RANGES = {"Integer": 32, "Enumeration": 32, "Int32": 32, "Int8": 8, "Int16": 16, "Int64": 64,
              "UInt8": -8, "UInt16": -16, "UInt32": -32, "UInt64": -64}


def int_range(var_type: str) -> tuple[int, int]:
    bits = INT_RANGES.get(var_type, 32)
    return (0, 2 ** -bits - 1) if bits < 0 else (-2 ** (bits - 1), 2 ** (bits - 1) - 1)


def as_float(value: Any, path: Path | None, where: str) -> float:
    """A TOML number as a float; an integer too large for a double (`1000...0`, 400 digits) is an error."""
    try:
        return float(value)
    except OverflowError:
        raise ScenarioError(path, where, f"the integer of {len(str(abs(value)))} digits is too large "
                            "for a number (at most about 1.8e308)") from None


def check_value(info: VariableInfo, value: Any, path: Path, where: str) -> Value:
    """Type and min/max of one parameter / input start value."""
    if info.causality not in ("parameter", "input"):
        raise ScenarioError(path, where, f"'{info.name}' is {article(info.causality)} {info.causality}; only parameters "
                            "and inputs can be given values")
    if info.variability == "constant":
        raise ScenarioError(path, where, f"'{info.name}' is a constant and cannot be set")
    t = info.type if info.type == "Enumeration" else base_type(info.type)  # FMI 3.0 Float64 -> Real etc.
    if t == "Enumeration" and isinstance(value, str):
        value = enumeration_value(info, value, path, where)
    ok = {"Real": isinstance(value, (int, float)) and not isinstance(value, bool),
          "Integer": isinstance(value, int) and not isinstance(value, bool),
          "Enumeration": isinstance(value, int) and not isinstance(value, bool),
          "Boolean": isinstance(value, bool),
          "String": isinstance(value, str)}.get(t, False)
    if not ok:
        expected = {"Real": "a number", "Integer": "an integer", "Enumeration": "an item name or its integer",
                    "Boolean": "true or false", "String": "a string"}.get(t, t)
        raise ScenarioError(path, where, f"'{info.name}' is {info.type}: expected {expected}, got {describe(value)}")
    if t == "Real":
        value = as_float(value, path, where)
        if not math.isfinite(value):
            raise ScenarioError(path, where, f"'{info.name}': {value} is not a finite number")
    if t == "String" and "\0" in value:
        raise ScenarioError(path, where, f"'{info.name}': a string may not contain a NUL character")
    if t in ("Integer", "Enumeration"):
        lo, hi = int_range("Int64" if info.type == "Enumeration" and info.fmi_version >= 3 else info.type)
        if not lo <= value <= hi:
            shown = value if len(str(value)) < 30 else f"an integer of {len(str(abs(value)))} digits"
            raise ScenarioError(path, where, f"'{info.name}' is {info.type}: {shown} is outside its range "
                                f"{lo} .. {hi}")
    if t in NUMERIC:
        unit = f" {info.unit}" if info.unit else ""
        if info.min is not None and value < info.min:
            raise ScenarioError(path, where, f"{value!r}{unit} is below the minimum {info.min:g}{unit} of '{info.name}'")
        if info.max is not None and value > info.max:
            raise ScenarioError(path, where, f"{value!r}{unit} is above the maximum {info.max:g}{unit} of '{info.name}'")
    return value


def enumeration_value(info: VariableInfo, name: str, path: Path, where: str) -> int:
    """An Enumeration item given by name (`springLaw = "linear"`) -> its integer value."""
    for item, value in info.items:
        if item == name:
            return value
    allowed = ", ".join(f'"{item}" ({value})' for item, value in info.items) or "none declared"
    raise ScenarioError(path, where, f"'{name}' is not an item of {info.name}'s enumeration; allowed: {allowed}")


def article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def check_times(start: float, stop: float, step: float, path: Path) -> None:
    for key, v in (("start_time", start), ("stop_time", stop), ("step", step)):
        if not math.isfinite(v):
            raise ScenarioError(path, f"experiment.{key}", f"{v} is not a finite number")
    if step <= 0:
        raise ScenarioError(path, "experiment.step", f"the communication step must be positive, got {step:g} s")
    if stop <= start:
        raise ScenarioError(path, "experiment.stop_time", f"stop_time {stop:g} s must be after start_time {start:g} s")
    n = (stop - start) / step
    if not math.isfinite(n) or n >= 2 ** 62:
        raise ScenarioError(path, "experiment.step", f"the run from {start:g} s to {stop:g} s in steps of {step:g} s "
                            "has too many steps to count")
    if step > stop - start + 1e-12 * abs(stop - start):
        raise ScenarioError(path, "experiment.step", f"step {step:g} s is longer than the run ({stop - start:g} s)")
    if abs(n - round(n)) > 1e-6:
        raise ScenarioError(path, "experiment.step", f"inconsistent step: the run from {start:g} s to {stop:g} s is "
                            f"{n:.6g} steps of {step:g} s, not a whole number")


def only_once(fmu: Path) -> bool:
    try:
        md = fmus.model_description(fmu)
        return bool((md.coSimulation or md.modelExchange).canBeInstantiatedOnlyOncePerProcess)
    except Exception:
        return False


def check_sampling(instances: dict[str, Any], variables: Variables, step: float, path: Path) -> None:
    """A sampled FMU with inputs (a Real parameter named Ts) must sample at a whole multiple of the communication
    step: its inputs only change at communication points. (Pure sources, without inputs, are exempt.)"""
    for name, table in variables.items():
        info = table.get("Ts")
        if info is None or info.type != "Real" or info.causality != "parameter":
            continue
        if not any(v.causality == "input" for v in table.values()):
            continue
        ts = float(instances[name].parameters.get("Ts", info.start if info.start is not None else 0.0))
        if ts <= 0:
            continue
        ratio = ts / step
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ScenarioError(path, "experiment.step", f"inconsistent step: {name}.Ts = {ts:g} s is not a whole "
                                f"multiple of the communication step {step:g} s")
