"""Writing a run's outputs: results.csv (units in the header), metrics.json, scenario.resolved.toml.

Every file is written atomically (temporary file + rename), so a failed or interrupted run never leaves
a half-written file under a final name.
"""
from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from . import tomlwrite
from .atomic import write_text
from ..master.run import Result
from ..study.metrics import MetricResult
from ..system.scenario import Scenario


def write_csv(path: Path, result: Result) -> None:
    names = list(result.values)
    header = ["time [s]"] + [f"{n} [{result.units.get(n) or '-'}]" for n in names]
    cols = [result.time] + [np.asarray(result.values[n], dtype=float) for n in names]
    table = np.column_stack(cols) if len(result.time) else np.zeros((0, len(cols)))
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.12g")
    write_text(path, buf.getvalue())


def read_csv(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str]]:
    """Inverse of write_csv: (time, values, units), as the tests read a run back."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2) if len(lines) > 1 else np.zeros((0, len(header)))
    values, units = {}, {}
    for j, h in enumerate(header[1:], start=1):
        name, _, unit = h.rpartition(" [")
        values[name] = data[:, j]
        unit = unit.rstrip("]")
        units[name] = "" if unit == "-" else unit
    return data[:, 0], values, units


def _clean(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return obj


def run_info(scenario: Scenario, result: Result) -> dict:
    return {"scenario": scenario.name, "description": scenario.description, "paper": scenario.paper,
            "source": str(scenario.path), "algorithm": result.algorithm, "order": result.order,
            "order_reason": result.order_reason, "start_time": scenario.start_time,
            "stop_time": scenario.stop_time, "step": scenario.step, "steps_done": result.steps,
            "status": "complete" if result.complete else "failed", "error": result.error,
            "warnings": result.warnings, "wall_time_s": result.wall_time,
            "sampling": "one row at start_time after initialization, then one after every communication step",
            "notes": scenario.notes}


def write_metrics(path: Path, scenario: Scenario, result: Result, metrics: list[MetricResult],
                  extra: dict | None = None) -> None:
    data = run_info(scenario, result)
    data["metrics"] = [m.as_dict() for m in metrics]
    if extra:
        data.update(extra)
    write_text(path, json.dumps(_clean(data), indent=2) + "\n")


def resolved_dict(sc: Scenario) -> dict:
    """The scenario as run: every value explicit, FMUs as absolute paths, sweeps expanded away per run."""
    d: dict = {"name": sc.name, "description": sc.description}
    if sc.paper:
        d["paper"] = sc.paper
    if sc.notes:
        d["notes"] = list(sc.notes)
    exp = {"start_time": sc.start_time, "stop_time": sc.stop_time, "step": sc.step, "algorithm": sc.algorithm}
    if sc.order:
        exp["order"] = list(sc.order)
    if sc.tolerance is not None:
        exp["tolerance"] = sc.tolerance
    d["experiment"] = exp
    d["instances"] = {n: {"fmu": str(i.fmu), "parameters": dict(i.parameters),
                          **({"logging": list(i.logging)} if i.logging else {})} for n, i in sc.instances.items()}
    d["record"] = list(sc.record)
    if sc.sweep:
        d["sweep"] = {"mode": sc.sweep_mode, "parameters": {k: list(v) for k, v in sc.sweep.items()},
                      **({"labels": list(sc.sweep_labels)} if sc.sweep_labels else {})}
    d["connections"] = [{"from": c.src, "to": c.dst} for c in sc.connections]
    d["metrics"] = [{"kind": m.kind, "name": m.name, "signal": m.signal, **dict(sorted(m.options.items())),
                     **({"paper": m.paper} if m.paper else {}), **({"note": m.note} if m.note else {})}
                    for m in sc.metrics]
    d["plots"] = [{k: v for k, v in (("figure", p.figure), ("title", p.title), ("series", p.series),
                                     ("labels", p.labels), ("display_unit", p.display_unit),
                                     ("ylabel", p.ylabel), ("normalize", p.normalize),
                                     ("subtract_ramp", p.subtract_ramp)) if v} for p in sc.plots]
    return {k: v for k, v in d.items() if v != []}


def write_resolved(path: Path, sc: Scenario) -> None:
    text = f"# Resolved from {sc.path}: the scenario exactly as run (vsj-cosim validate/run accept it).\n"
    write_text(path, text + tomlwrite.dumps(resolved_dict(sc)))
