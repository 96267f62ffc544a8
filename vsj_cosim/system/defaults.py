"""The FMUs' DefaultExperiment where a scenario leaves start_time, stop_time or step out (one FMU: its values;
several: the value they agree on, else the key must be given), and each FMU's own default tolerance unless
the scenario sets one (as fmpy.simulate_fmu does). `origins` says where each value came from, for the header."""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError
from ..fmi import fmus

KEYS = {"start_time": "startTime", "stop_time": "stopTime", "step": "stepSize"}


def _default(fmu: Path, attribute: str) -> float | None:
    exp = fmus.model_description(fmu).defaultExperiment
    value = getattr(exp, attribute, None) if exp is not None else None
    return None if value in (None, "") else float(value)


def fill_experiment(exp: dict, instances: dict, path: Path) -> dict[str, str]:
    """Fill exp's missing start_time/stop_time/step from the instances' DefaultExperiments, in place;
    returns key -> where its value came from ("scenario", "DefaultExperiment of <instances>", "default")."""
    origins: dict[str, str] = {}
    for key, attribute in KEYS.items():
        if exp.get(key) is not None:
            origins[key] = "scenario"
            continue
        declared = {name: _default(spec.fmu, attribute) for name, spec in instances.items()}
        declared = {n: v for n, v in declared.items() if v is not None}
        values = set(declared.values())
        if len(values) == 1:
            exp[key] = values.pop()
            origins[key] = f"DefaultExperiment of {', '.join(declared)}"
        elif values:
            listed = ", ".join(f"{n}: {v:g}" for n, v in declared.items())
            raise ScenarioError(path, f"experiment.{key}", f"not given, and the FMUs' DefaultExperiment "
                                f"{attribute} values differ ({listed}): give experiment.{key}")
        elif key == "start_time":
            exp[key] = 0.0
            origins[key] = "default"
        else:
            raise ScenarioError(path, f"experiment.{key}", "required key is missing (and no FMU declares a "
                                f"DefaultExperiment {attribute})")
    return origins


def tolerances(tolerance: float | None, instances: dict) -> dict[str, float | None]:
    """Per instance: the scenario's tolerance, else its FMU's DefaultExperiment tolerance (else none)."""
    return {name: tolerance if tolerance is not None else _default(spec.fmu, "tolerance")
            for name, spec in instances.items()}
