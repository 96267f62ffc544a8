"""The settings that decide what one of our models is (its model.toml's [model].summary: for the joint, which
drive, which reading of the rating, the spring reaction, the friction lever), with the values a scenario runs
them at: the header of every run and metrics.json state them, so that no figure is read without them."""
from __future__ import annotations

from ..fmi import fmus
from .checks import Value


def _shown(value: Value, items: tuple[tuple[str, int], ...]) -> Value:
    """An Enumeration value by its item name; anything else as it is."""
    if items and isinstance(value, int) and not isinstance(value, bool):
        return next((name for name, v in items if v == value), value)
    return value


def model_settings(sc) -> dict[str, dict[str, Value]]:
    """instance -> {parameter: value} for each instance of our FMUs that declares a summary (in declaration
    order); the value the scenario sets, else the FMU's default."""
    own = set(fmus.own_fmu_names())
    out: dict[str, dict[str, Value]] = {}
    for name, spec in sc.system.instances.items():
        if spec.fmu_ref not in own:
            continue
        shown = {}
        for param in fmus.own_fmu_summary(spec.fmu_ref):
            info = sc.system.variables[name].get(param)
            if info is not None:
                shown[param] = _shown(spec.parameters.get(param, info.start), info.items)
        if shown:
            out[name] = shown
    return out
