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
    return {"scenario": scenario.name, "description": scenario.description, "paper": scenario.study.paper,
            "source": str(scenario.path), "algorithm": result.algorithm, "order": result.order,
            "order_reason": result.order_reason, "start_time": scenario.experiment.start_time,
            "stop_time": scenario.experiment.stop_time, "step": scenario.experiment.step, "steps_done": result.steps,
            "status": {"error": "failed"}.get(result.status, result.status), "error": result.error,
            **({"ended_by": result.status_instance, "ended_at": result.status_time}
               if result.status != "complete" and result.status_instance else {}),
            "warnings": result.warnings, "wall_time_s": result.wall_time,
            **({"adaptive": result.adaptive} if getattr(result, "adaptive", None) else {}),
            "sampling": "one row at start_time after initialization, then one after every communication step",
            **({"model_settings": settings} if (settings := model_settings(scenario)) else {}),
            "notes": scenario.study.notes}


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
    if sc.study.paper:
        d["paper"] = sc.study.paper
    if sc.study.notes:
        d["notes"] = list(sc.study.notes)
    e = sc.experiment
    exp = {"start_time": e.start_time, "stop_time": e.stop_time, "step": e.step, "algorithm": e.algorithm}
    if sc.experiment.order:
        exp["order"] = list(sc.experiment.order)
    if sc.experiment.tolerance is not None:
        exp["tolerance"] = sc.experiment.tolerance
    if sc.experiment.record_interval is not None:
        exp["record_interval"] = sc.experiment.record_interval
    if sc.options.on_nonfinite != "stop":
        exp["on_nonfinite"] = sc.options.on_nonfinite
    if not sc.options.reuse_instances:
        exp["reuse_instances"] = False
    if e.iterate is not None:
        exp["iterate"] = {"tolerance": e.iterate.tolerance, "max_iterations": e.iterate.max_iterations}
    if e.adaptive is not None:
        exp["adaptive"] = {"tolerance": e.adaptive.tolerance, "min_step": e.adaptive.min_step,
                           "max_step": e.adaptive.max_step}
    d["experiment"] = exp
    d["instances"] = {n: {"fmu": str(i.fmu), "parameters": dict(i.parameters),
                          **({"logging": list(i.logging)} if i.logging else {}),
                          **({"inputs": str(i.inputs)} if getattr(i, "inputs", None) else {}),
                          **({"step_ratio": i.step_ratio} if getattr(i, "step_ratio", 1) > 1 else {}),
                          **({"interface": "ME", "solver": i.solver.as_table()}
                             if getattr(i, "interface", "CS") == "ME" and i.solver is not None else {})}
                      for n, i in sc.system.instances.items()}
    d["record"] = list(sc.experiment.record)
    if sc.study.sweep:
        d["sweep"] = {"mode": sc.study.sweep_mode, "parameters": {k: list(v) for k, v in sc.study.sweep.items()},
                      **({"labels": list(sc.study.sweep_labels)} if sc.study.sweep_labels else {})}
    if sc.study.uncertainty:  # resolved: absolute spreads, as sampled
        d["uncertainty"] = {k: u.parameters() for k, u in sc.study.uncertainty.items()}
    d["connections"] = [{"from": c.src, "to": c.dst} for c in sc.system.connections]
    d["metrics"] = [{"kind": m.kind, "name": m.name, "signal": m.signal, **dict(sorted(m.options.items())),
                     **({"paper": m.paper} if m.paper else {}), **({"note": m.note} if m.note else {}),
                     **({"bound": m.bound} if m.bound else {})}
                    for m in sc.study.metrics]
    d["plots"] = [{k: v for k, v in (("figure", p.figure), ("title", p.title), ("series", p.series),
                                     ("labels", p.labels), ("display_unit", p.display_unit),
                                     ("ylabel", p.ylabel), ("normalize", p.normalize),
                                     ("subtract_ramp", p.subtract_ramp),
                                     ("layout", "" if p.layout == "overlay" else p.layout)) if v} for p in sc.study.plots]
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
