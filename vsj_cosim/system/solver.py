"""`[instances.X] interface` and `solver`: which FMI interface an instance runs through, and for a Model
Exchange instance the integrator the master steps it with (vsj_cosim.fmi.model_exchange).

interface = "CS" or "ME"; not given: "CS" if the FMU has a CoSimulation element, else "ME" (an FMU with both
keeps using its own co-simulation integrator unless the scenario asks for ME).
solver = { name = "cvode", rtol, atol, max_step }: only for ME instances. rtol not given: the instance's
tolerance (experiment.tolerance, else the FMU's DefaultExperiment tolerance), else DEFAULT_RTOL (1e-6); atol not
given: rtol times each state's nominal (as fmpy.simulate_fmu does); max_step not given: (stop_time -
start_time) / 50 (as fmpy.simulate_fmu does), so the root finder sees every sign change of an event
indicator that lasts longer than that.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..fmi.solver_spec import SOLVERS, SolverSpec
from .checks import as_float, check_table, describe, join_key

INTERFACES = ("CS", "ME")
SOLVER_KEYS = {"name": (str, "cvode"), "rtol": ((int, float), None), "atol": ((int, float), None),
               "max_step": ((int, float), None)}


def parse_interface(value: str | None, has_cs: bool, has_me: bool, fmi_version: int, fmu: Path, path: Path,
                    where: str) -> str:
    """The interface an instance runs through; ScenarioError naming the key if the FMU lacks it."""
    if value is not None and value not in INTERFACES:
        raise ScenarioError(path, join_key(where, "interface"), f"expected \"CS\" or \"ME\", got {describe(value)}")
    if value is None:
        value = "CS" if has_cs else "ME"
    if value == "CS" and not has_cs:
        raise ScenarioError(path, join_key(where, "interface"), f"{fmu.name} has no CoSimulation interface "
                            "(it declares ModelExchange only: interface = \"ME\", or leave the key out)")
    if value == "ME" and not has_me:
        raise ScenarioError(path, join_key(where, "interface"), f"{fmu.name} has no ModelExchange interface")
    if value == "ME" and fmi_version == 1:
        raise ScenarioError(path, join_key(where, "interface"), f"{fmu.name} is an FMI 1.0 Model Exchange FMU: "
                            "the master runs Model Exchange FMUs of FMI 2.0 and 3.0")
    return value


def parse_solver(raw: Any, interface: str, path: Path, where: str) -> SolverSpec | None:
    """The `solver` table of an instance (None: not given); ScenarioError naming the key for a bad value."""
    where = join_key(where, "solver")
    if raw is None:
        return SolverSpec() if interface == "ME" else None
    if interface != "ME":
        raise ScenarioError(path, where, "a solver is for Model Exchange instances (interface = \"ME\"); a "
                            "Co-Simulation FMU integrates itself")
    t = check_table(raw, SOLVER_KEYS, path, where)
    if t["name"] not in SOLVERS:
        raise ScenarioError(path, join_key(where, "name"), f"unknown solver {t['name']!r} (available: "
                            f"{', '.join(SOLVERS)})")
    values: dict[str, float | None] = {}
    for key, upper in (("rtol", 1.0), ("atol", math.inf), ("max_step", math.inf)):
        if t[key] is None:
            values[key] = None
            continue
        v = as_float(t[key], path, join_key(where, key))
        if not (0.0 < v < upper):
            bound = "between 0 and 1 (exclusive)" if key == "rtol" else "positive and finite"
            raise ScenarioError(path, join_key(where, key), f"expected a number {bound}, got {describe(t[key])}")
        values[key] = v
    return SolverSpec(t["name"], values["rtol"], values["atol"], values["max_step"])
