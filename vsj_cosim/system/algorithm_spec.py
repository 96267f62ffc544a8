"""The scenario keys of the stepping algorithms' settings beside experiment.algorithm: an instance's
`step_ratio` (multi-rate) and `[experiment.adaptive]` (the error-controlled communication step). Parsed and
checked here; the master (vsj_cosim.master.algorithms, master.adaptive) does what they say."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..fmi import fmus
from .checks import as_float, check_table, describe

ADAPTIVE_KEYS = {"tolerance": ((int, float), ...), "min_step": ((int, float), None),
                 "max_step": ((int, float), None)}


@dataclass(frozen=True)
class AdaptiveSpec:
    """[experiment.adaptive]: each communication step's local coupling error is estimated by step doubling (one
    step of h against two of h / 2 from the same restored states) and kept at or below `tolerance` (relative to
    max(1, |value|), over the connected Real outputs); h is chosen between min_step and max_step, and every step
    ends on a row of the experiment's time grid (start_time + k * step), which stays the record's."""
    tolerance: float
    min_step: float
    max_step: float


def parse_step_ratio(value: Any, path: Path, where: str) -> int:
    """An instance's step_ratio: a whole number >= 1 (1 when not given)."""
    if value is None:
        return 1
    if isinstance(value, bool) or not isinstance(value, int) or value < 1 or value > 2 ** 31 - 1:
        raise ScenarioError(path, f"{where}.step_ratio", f"expected a whole number of base steps >= 1, got "
                            f"{describe(value)}")
    return int(value)


def check_step_ratios(ratios: dict[str, int], n_steps: int, path: Path) -> None:
    """Every multi-rate instance's macro steps end on the run's end: n_steps is a multiple of its ratio."""
    for name, ratio in ratios.items():
        if ratio > 1 and n_steps % ratio:
            raise ScenarioError(path, f"instances.{name}.step_ratio", f"{ratio} does not divide the run's {n_steps} "
                                "steps: its last macro step would end after stop_time (change stop_time or step)")


def parse_adaptive(raw: Any, step: float, path: Path) -> AdaptiveSpec:
    t = check_table(raw, ADAPTIVE_KEYS, path, "experiment.adaptive")
    values = {}
    for key, default in (("tolerance", None), ("min_step", step * 1e-3), ("max_step", step)):
        value = default if t[key] is None else as_float(t[key], path, f"experiment.adaptive.{key}")
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(path, f"experiment.adaptive.{key}", f"expected a positive finite number, got {value:g}")
        values[key] = value
    if values["max_step"] > step * (1 + 1e-12):
        raise ScenarioError(path, "experiment.adaptive.max_step", f"{values['max_step']:g} s is longer than "
                            f"experiment.step ({step:g} s): every adaptive step ends on a row of the step's grid")
    if values["min_step"] > values["max_step"]:
        raise ScenarioError(path, "experiment.adaptive.min_step", f"{values['min_step']:g} s is longer than max_step "
                            f"({values['max_step']:g} s)")
    return AdaptiveSpec(values["tolerance"], values["min_step"], values["max_step"])


def check_states(instances: dict, path: Path, key: str, why: str) -> None:
    """ScenarioError naming `key` if an instance's FMU cannot get and set its state."""
    for inst, spec in instances.items():
        cs = fmus.model_description(spec.fmu).coSimulation
        if not getattr(cs, "canGetAndSetFMUstate", False):
            raise ScenarioError(path, key, f"instance '{inst}' ({spec.fmu.name}) cannot get and set its state (its "
                                f"model description does not say canGetAndSetFMUstate = true): {why}")


def check_algorithm_keys(exp: dict, instances: dict, start: float, stop: float, step: float,
                         path: Path) -> AdaptiveSpec | None:
    """The checks of a scenario's step ratios and its [experiment.adaptive] (parsed), together."""
    n_steps = int(round((stop - start) / step))
    ratios = {name: spec.step_ratio for name, spec in instances.items()}
    check_step_ratios(ratios, n_steps, path)
    if exp.get("adaptive") is None:
        return None
    adaptive = parse_adaptive(exp["adaptive"], step, path)
    if any(r > 1 for r in ratios.values()):
        raise ScenarioError(path, "experiment.adaptive", "an adaptive communication step and instances with a "
                            "step_ratio cannot be combined (remove one of them)")
    if exp.get("iterate") is not None:
        raise ScenarioError(path, "experiment.adaptive", "[experiment.adaptive] and [experiment.iterate] cannot be "
                            "combined (remove one of them)")
    check_states(instances, path, "experiment.adaptive", "an adaptive step is taken twice from restored states")
    return adaptive
