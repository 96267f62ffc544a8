"""Loading and instantiating the FMUs of a run: each FMU library stays loaded, with its fmi2 functions'
ctypes signatures, for the process (fmpy_adapter.FMU2SlaveCached); an instance is instantiated from the cached
extraction (vsj_cosim.fmi.fmus.unzipped), set up and given its parameters."""
from __future__ import annotations

from typing import Any, Callable

from fmpy import fmi1, fmi2

from . import fmus
from .fmpy_adapter import FMU2SlaveCached, function
from .log import FmuLog
from .types import BASE_TYPE, ERROR, WARNING
from ..system.scenario import Scenario

STATUS_CATEGORIES = ("logStatusWarning", "logStatusError", "logStatusDiscard", "logStatusFatal")


class LoadedInstance:
    """One instantiated FMU with its prebuilt per-step calls (vsj_cosim.master.layout.prebuild_calls)."""

    def __init__(self, name: str, slave: fmi2.FMU2Slave):
        self.name = name
        self.slave = slave
        self.c = slave.component
        self.do_step = function(slave, "fmi2DoStep")
        self.pushes: list[tuple] = []   # (fn, c, vr, n, buf, store, idx, view)
        self.fetches: list[tuple] = []   # (fn, c, vr, n, buf)


def call(log: FmuLog, inst: str, t: float, function: str, fn: Callable[..., Any], *args: Any) -> Any:
    """fn(*args) (an fmpy slave method), its failure turned into a SimulationError naming `function`."""
    try:
        return fn(*args)
    except fmi1.FMICallException as exc:
        raise log.failure(inst, function, t, exc.status) from None


def instantiate(scenario: Scenario, inst: str, callbacks, log: FmuLog) -> LoadedInstance:
    """Instantiate (from the cached extraction), switch on the status log categories, set up, set parameters."""
    spec = scenario.instances[inst]
    t0 = scenario.start_time
    md = fmus.model_description(spec.fmu)
    slave = FMU2SlaveCached(guid=md.guid, unzipDirectory=str(fmus.unzipped(spec.fmu)),
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst)
    categories = list(spec.logging) or [c.name for c in md.logCategories if c.name in STATUS_CATEGORIES]
    try:
        # loggingOn=False, then only the wanted categories: some FMUs switch on every category (even
        # per-call logging) with loggingOn, which would cost a Python callback per FMI call.
        slave.instantiate(callbacks=callbacks, loggingOn=False)
    except Exception:
        raise log.failure(inst, "fmi2Instantiate", t0, ERROR) from None
    rt = LoadedInstance(inst, slave)
    if categories:
        call(log, inst, t0, "fmi2SetDebugLogging", slave.setDebugLogging, True, categories)
    call(log, inst, t0, "fmi2SetupExperiment", slave.setupExperiment, scenario.tolerance, t0, scenario.stop_time)
    _set_parameters(log, rt, spec.parameters, scenario.variables[inst], t0)
    return rt


def _set_parameters(log: FmuLog, rt: LoadedInstance, params: dict, table: dict, t0: float) -> None:
    groups: dict[str, tuple[list[int], list]] = {}
    for name, value in params.items():
        info = table[name]
        key = BASE_TYPE[info.type]
        vrs, vals = groups.setdefault(key, ([], []))
        vrs.append(info.vr)
        vals.append(value)
    set_functions = {"Real": rt.slave.setReal, "Integer": rt.slave.setInteger, "Boolean": rt.slave.setBoolean,
               "String": rt.slave.setString}
    for key, (vrs, vals) in groups.items():
        call(log, rt.name, t0, f"fmi2Set{key}", set_functions[key], vrs, vals)


def terminate(instances: list[LoadedInstance], log: FmuLog, t: float) -> None:
    """fmi2Terminate every instance; a status worse than fmi2Warning is a SimulationError."""
    for rt in instances:
        st = function(rt.slave, "fmi2Terminate")(rt.c)
        if st > WARNING:
            raise log.failure(rt.name, "fmi2Terminate", t, st)


def free(instances: list[LoadedInstance]) -> None:
    """Free every instance and drop its library reference, whatever state it is in."""
    for rt in instances:
        try:
            function(rt.slave, "fmi2FreeInstance")(rt.c)
            rt.slave.freeLibrary()
        except Exception:
            pass

