"""Writing a run's metrics.json and scenario.resolved.toml (results.csv: vsj_cosim.output.csv_writer,
results.mat: .mat_writer, results.parquet: .parquet_writer; read_csv and write_csv are re-exported here).

Every file is written atomically (temporary file + rename), so a failed or interrupted run never leaves
a half-written file under a final name. The resolved scenario is written by tomli-w: the standard
library reads TOML but does not write it.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import tomli_w

from ..system.settings import model_settings
from .atomic import write_text
from .csv_writer import read_csv, write_csv

if TYPE_CHECKING:
    from ..master.run import Result
    from ..result import MetricResult
    from ..system.scenario import Scenario

__all__ = ["read_csv", "resolved_dict", "run_info", "write_csv", "write_metrics", "write_resolved"]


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
            "status": {"error": "failed"}.get(result.status, result.status), "error": result.error,
            **({"ended_by": result.status_instance, "ended_at": result.status_time}
               if result.status != "complete" and result.status_instance else {}),
            "warnings": result.warnings, "wall_time_s": result.wall_time,
            **({"adaptive": result.adaptive} if getattr(result, "adaptive", None) else {}),
            "sampling": "one row at start_time after initialization, then one after every communication step",
            **({"model_settings": settings} if (settings := model_settings(scenario)) else {}),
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
    if getattr(sc, "record_interval", None) is not None:
        exp["record_interval"] = sc.record_interval
    if getattr(sc, "on_nonfinite", "stop") != "stop":
        exp["on_nonfinite"] = sc.on_nonfinite
    if not getattr(sc, "reuse_instances", True):
        exp["reuse_instances"] = False
    if getattr(sc, "iterate", None) is not None:
        exp["iterate"] = {"tolerance": sc.iterate.tolerance, "max_iterations": sc.iterate.max_iterations}
    if getattr(sc, "adaptive", None) is not None:
        exp["adaptive"] = {"tolerance": sc.adaptive.tolerance, "min_step": sc.adaptive.min_step,
                           "max_step": sc.adaptive.max_step}
    d["experiment"] = exp
    d["instances"] = {n: {"fmu": str(i.fmu), "parameters": dict(i.parameters),
                          **({"logging": list(i.logging)} if i.logging else {}),
                          **({"inputs": str(i.inputs)} if getattr(i, "inputs", None) else {}),
                          **({"step_ratio": i.step_ratio} if getattr(i, "step_ratio", 1) > 1 else {}),
                          **({"interface": "ME", "solver": i.solver.as_table()}
                             if getattr(i, "interface", "CS") == "ME" and i.solver is not None else {})}
                      for n, i in sc.instances.items()}
    d["record"] = list(sc.record)
    if sc.sweep:
        d["sweep"] = {"mode": sc.sweep_mode, "parameters": {k: list(v) for k, v in sc.sweep.items()},
                      **({"labels": list(sc.sweep_labels)} if sc.sweep_labels else {})}
    if getattr(sc, "uncertainty", None):  # resolved: absolute spreads, as sampled
        d["uncertainty"] = {k: u.parameters() for k, u in sc.uncertainty.items()}
    d["connections"] = [{"from": c.src, "to": c.dst} for c in sc.connections]
    d["metrics"] = [{"kind": m.kind, "name": m.name, "signal": m.signal, **dict(sorted(m.options.items())),
                     **({"paper": m.paper} if m.paper else {}), **({"note": m.note} if m.note else {}),
                     **({"bound": m.bound} if m.bound else {})}
                    for m in sc.metrics]
    d["plots"] = [{k: v for k, v in (("figure", p.figure), ("title", p.title), ("series", p.series),
                                     ("labels", p.labels), ("display_unit", p.display_unit),
                                     ("ylabel", p.ylabel), ("normalize", p.normalize),
                                     ("subtract_ramp", p.subtract_ramp),
                                     ("layout", "" if p.layout == "overlay" else p.layout)) if v} for p in sc.plots]
    return {k: v for k, v in d.items() if v != []}


def write_resolved(path: Path, sc: Scenario) -> None:
    text = f"# Resolved from {sc.path}: the scenario exactly as run (vsj-cosim validate/run accept it).\n"
    write_text(path, text + tomli_w.dumps(_toml_safe(resolved_dict(sc))))


def _toml_safe(obj):
    """tomli-w writes lists, dicts and scalars; tuples (e.g. a sweep's values) become lists."""
    if isinstance(obj, dict):
        return {k: _toml_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_toml_safe(v) for v in obj]
    return obj
