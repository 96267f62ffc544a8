"""Driving an instance's input by a given time series instead of its connection: the recorded inputs of
`vsj-cosim fit --drive` and the stepped sine of `vsj-cosim freqresp`.

The series goes through the master's input-table mechanism (vsj_cosim.system.inputs): the value set
before step k is the series at t_k, interpolated linearly between its rows (a continuous Real), and the
value set in initialization mode is the one at start_time. So a series sampled on the communication grid
gives, at row k, the value applied over the step from t_k to t_k+1 -- not what the master records for an
input at row k (the value of the step that ended at t_k: one row later).

The connection that drove the input (if any) is removed from the copy; an input table the instance
already has keeps its other columns.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..system.inputs import InputTable
from ..system.scenario import Scenario


@dataclass
class DrivenTable:
    """An instance's input tables, one per column, each with its own time grid (an instance's table from
    the scenario file and a driven series may have different rows). Duck-types InputTable for
    vsj_cosim.master.plan.input_tables and vsj_cosim.system.limits (`columns`, `samples`)."""
    tables: dict[str, InputTable]

    @property
    def columns(self) -> dict[str, np.ndarray]:
        return {name: table.columns[name] for name, table in self.tables.items()}

    def samples(self, name: str, start: float, step: float, n_steps: int) -> tuple[float, np.ndarray]:
        return self.tables[name].samples(name, start, step, n_steps)


def check_input(sc: Scenario, key: str, option: str) -> tuple[str, str]:
    """(instance, variable) of a Real input of the scenario; ScenarioError naming the option otherwise."""
    inst, dot, var = key.partition(".")
    if not dot or inst not in sc.system.instances:
        raise ScenarioError(sc.path, option, f"'{key}': unknown instance '{inst}' (instances: "
                            f"{', '.join(sc.system.instances)})")
    info = sc.system.variables[inst].get(var)
    if info is None:
        inputs = [n for n, i in sc.system.variables[inst].items() if i.causality == "input"]
        raise ScenarioError(sc.path, option, f"'{key}': instance '{inst}' has no variable '{var}' "
                            f"(its inputs: {', '.join(inputs) or 'none'})")
    if info.causality != "input" or info.type != "Real":
        raise ScenarioError(sc.path, option, f"'{key}' is a {info.type} {info.causality}; only Real inputs can "
                            "be driven by a series")
    return inst, var


def drive(sc: Scenario, series: dict[str, tuple[np.ndarray, np.ndarray]], source: Path | None = None,
          option: str = "--drive") -> tuple[Scenario, list[str]]:
    """A copy of `sc` whose inputs `inst.var` follow series[inst.var] = (time, values); returns it and a
    note per replaced connection ("controller.tau_R -> plant.tau_R replaced by ...")."""
    instances = sc.system.copied_instances()
    notes: list[str] = []
    replaced = set()
    for key, (time, values) in series.items():
        inst, var = check_input(sc, key, option)
        time = np.asarray(time, dtype=np.float64)
        values = np.asarray(values, dtype=np.float64)
        if time.shape != values.shape or time.size == 0 or np.any(np.diff(time) < 0):
            raise ValueError(f"{key}: the series needs equal, non-empty time and value arrays, time not decreasing")
        spec = instances[inst]
        tables = dict(spec.input_table.tables) if isinstance(spec.input_table, DrivenTable) else \
            {n: spec.input_table for n in spec.input_table.columns} if spec.input_table is not None else {}
        tables[var] = InputTable(source or sc.path, time, {var: values}, {var: True})
        spec.input_table = DrivenTable(tables)
        replaced.add(key)
    kept = []
    for c in sc.system.connections:
        if c.dst in replaced:
            notes.append(f"the connection {c.src} -> {c.dst} is replaced by the given series")
        else:
            kept.append(c)
    return sc.with_system(instances=instances, connections=kept), notes
