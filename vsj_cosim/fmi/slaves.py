"""Loading and instantiating the FMUs of a run: each FMU library stays loaded, with its fmi2 functions'
ctypes signatures, for the process (fmpy_adapter.FMU2SlaveCached); an instance is instantiated from the cached
extraction (vsj_cosim.fmi.fmus.unzipped), set up and given its parameters. In a sweep worker an instance
kept from the previous combination (vsj_cosim.fmi.instance_cache) is reset instead, given back every start
value its model description declares for an input or a parameter (reset_start_values: fmi2Reset is not trusted
to do that), then set up and given its parameters by the same calls as a new one."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import ctypes

from fmpy import fmi1, fmi2

from . import fmus, log as fmu_log
from .fmpy_adapter import (FMU2SlaveCached, FMU3SlaveCached, fix_fmi1_status_types, fmi1_callbacks, fmi3_log_callback,
                           function)
from .instance_cache import InstanceCache, Kept, free_slave, key_of
from .log import FmuLog
from .model_exchange import ModelExchangeInstance, model_class
from .solver_spec import SolverSpec
from .types import BASE_TYPE, ERROR, FMI3_KINDS, OK, TERMINATED, WARNING
STATUS_CATEGORIES = ("logStatusWarning", "logStatusError", "logStatusDiscard", "logStatusFatal")




class LoadedInstance:
    """One instantiated FMU with its prebuilt per-step calls (vsj_cosim.master.layout.prebuild_calls).

    do_step(c, t, h, noSetPrior) returns the FMI status of the step (TERMINATED when the FMU asked to
    end the run), whatever the FMI version; `prefix` is "fmi2" or "fmi3" for the function names."""

    def __init__(self, name: str, slave, fmi_version: int = 2, tolerance: float | None = None,
                 start_time: float = 0.0, stop_time: float | None = None):
        self.name = name
        self.slave = slave
        self.c = slave.component
        self.fmi_version = fmi_version
        self.prefix = f"fmi{fmi_version}"
        self.tolerance, self.start_time, self.stop_time = tolerance, start_time, stop_time
        self.do_step = {1: _fmi1_do_step, 2: lambda s: function(s, "fmi2DoStep"), 3: _fmi3_do_step}[fmi_version](slave)
        self.pushes: list = []   # vsj_cosim.master.layout.PushCall records (fn, c, vr, n, buf, store, idx, view)
        self.fetches: list = []  # vsj_cosim.master.layout.FetchCall records (fn, c, vr, n, buf)
        self.callback = None            # FMI 3.0: this instance's log callback, kept alive with it
        self.kept: Kept | None = None   # in a sweep worker: what the instance cache keeps after the run
        self.variables: dict = {}       # name -> VariableInfo (fmi.variables), to name a variable in a message

    def enter_initialization_mode(self) -> None:
        if self.fmi_version == 1:  # FMI 1.0 has no initialization mode: inputs are set before fmi1InitializeSlave
            return
        if self.fmi_version < 3:
            self.slave.enterInitializationMode()
        else:  # FMI 3.0 takes the experiment here (FMI 2.0 took it in fmi2SetupExperiment)
            self.slave.enterInitializationMode(tolerance=self.tolerance, startTime=self.start_time,
                                               stopTime=self.stop_time)

    def exit_initialization_mode(self) -> None:
        if self.fmi_version == 1:
            self.slave.initialize(tStart=self.start_time, stopTime=self.stop_time)
        else:
            self.slave.exitInitializationMode()

    def terminated(self) -> bool:
        """FMI 2.0, after fmi2Discard: whether the FMU asks to end the run (fmi2Terminated)."""
        if self.fmi_version != 2:
            return False
        value = fmi2.fmi2Boolean()
        st = function(self.slave, "fmi2GetBooleanStatus")(self.c, fmi2.fmi2Terminated, ctypes.byref(value))
        return st == OK and bool(value.value)


def _fmi1_do_step(slave):
    """fmi1DoStep as do_step(c, t, h, newStep) -> status (fmi1Boolean is a char)."""
    f1 = function(slave, "fmi1DoStep")

    def do_step(c, t, h, new_step):
        return f1(c, t, h, b"\x01" if new_step else b"\x00")
    do_step.__name__ = "fmi1DoStep"
    return do_step


def _fmi3_do_step(slave):
    """fmi3DoStep as do_step(c, t, h, noSetPrior) -> status (TERMINATED on terminateSimulation)."""
    f3 = function(slave, "fmi3DoStep")
    event, terminate, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
    refs = (ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early), ctypes.byref(last))

    def do_step(c, t, h, no_set_prior):
        st = f3(c, t, h, bool(no_set_prior), *refs)
        return TERMINATED if st <= WARNING and terminate.value else st
    do_step.__name__ = "fmi3DoStep"
    return do_step


def call(log: FmuLog, inst: str, t: float, function: str, fn: Callable[..., Any], *args: Any) -> Any:
    """fn(*args) (an fmpy slave method), its failure turned into a SimulationError naming `function`."""
    try:
        return fn(*args)
    except fmi1.FMICallException as exc:
        raise log.failure(inst, function, t, exc.status) from None


@dataclass
class InstanceSetup:
    """What instantiating one FMU instance needs (the master takes it from its scenario): the FMU file,
    the variables' table (vsj_cosim.fmi.variables) and parameter values by variable name, the log categories
    to switch on (none given: the status categories the FMU has), the tolerance and the experiment's times (s)."""
    name: str
    fmu: Path
    variables: dict
    parameters: dict = field(default_factory=dict)
    logging: list[str] = field(default_factory=list)
    tolerance: float | None = None
    start_time: float = 0.0
    stop_time: float | None = None
    interface: str = "CS"                # "ME": through the FMU's Model Exchange interface (model_exchange.py)
    solver: SolverSpec | None = None     # its integrator's settings (ME only)


def instantiate(setup: InstanceSetup, callbacks, log: FmuLog,
                cache: InstanceCache | None = None) -> LoadedInstance:
    """Instantiate (from the cached extraction) or reset an instance kept in `cache`, switch on the status
    log categories, set up, set parameters."""
    inst = setup.name
    t0 = setup.start_time
    md = fmus.model_description(setup.fmu)
    version = int(md.fmiVersion[0])
    prefix = f"fmi{version}"
    me = setup.interface == "ME"
    # FMI 1.0 has no reset; a Model Exchange instance's integrator lives for one run only
    key = key_of(inst, setup.fmu) if cache is not None and version > 1 and not me else None
    kept = cache.take(key) if key is not None else None
    if kept is not None and not _reset(kept, setup.variables):
        free_slave(kept.slave, kept.version)
        kept = None
    if kept is None:
        kept = _new_instance(md, setup.fmu, inst, version, callbacks, log, t0, me)
        kept.key = key
    kept.log_target[0] = log
    slave = kept.slave
    categories = list(setup.logging) or [c.name for c in md.logCategories if c.name in STATUS_CATEGORIES]
    tolerance = setup.tolerance
    rt = (ModelExchangeInstance(inst, slave, version, md, setup.solver or SolverSpec(), log, tolerance, t0,
                                setup.stop_time) if me else
          LoadedInstance(inst, slave, version, tolerance, t0, setup.stop_time))
    rt.callback = kept.callback
    rt.variables = setup.variables
    rt.kept = kept if key is not None else None
    try:
        if categories and version > 1:  # FMI 1.0 has no log categories
            call(log, inst, t0, f"{prefix}SetDebugLogging", slave.setDebugLogging, True, categories)
        if version == 2:
            call(log, inst, t0, "fmi2SetupExperiment", slave.setupExperiment, tolerance, t0, setup.stop_time)
        _set_parameters(log, rt, setup.parameters, setup.variables, t0)
    except BaseException:  # the run never sees this instance, so it would not free it
        free_slave(slave, version)
        raise
    return rt


def _new_instance(md, fmu, inst: str, version: int, callbacks, log: FmuLog, t0: float, me: bool = False) -> Kept:
    """A new slave (me: an fmpy FMU2Model / FMU3Model of the FMU's Model Exchange interface)."""
    cls = model_class(version) if me else {1: fmi1.FMU1Slave, 2: FMU2SlaveCached, 3: FMU3SlaveCached}[version]
    interface = md.modelExchange if me else md.coSimulation
    slave = cls(guid=md.guid, unzipDirectory=str(fmus.unzipped(fmu)),
                modelIdentifier=interface.modelIdentifier, instanceName=inst)
    if version == 1:
        fix_fmi1_status_types(slave)
    kept = Kept(None, slave, version)  # type: ignore[arg-type]
    try:
        # loggingOn=False, then only the wanted categories: some FMUs switch on every category (even
        # per-call logging) with loggingOn, which would cost a Python callback per FMI call.
        if version == 3:
            kept.callback = fmi3_log_callback(_fmi3_forward(kept.log_target, inst.encode()))
            slave.instantiate(loggingOn=False, logMessage=kept.callback)
        elif version == 1:
            kept.callback = fmi1_callbacks(lambda name, st, cat, msg: log._on_message(None, name, st, cat, msg),
                                           inst.encode())
            slave.instantiate(functions=kept.callback, loggingOn=False)
            if not slave.component:
                raise RuntimeError("fmi1InstantiateSlave returned NULL")
        else:
            slave.instantiate(callbacks=callbacks, loggingOn=False)
    except Exception:
        raise log.failure(inst, f"fmi{version}Instantiate", t0, ERROR) from None
    return kept


def _fmi3_forward(target: list, name: bytes):
    """FMI 3.0 messages to target[0], the FmuLog of the run the instance is in (None: dropped): an instance
    kept for the next combination keeps its callback, so the callback must follow it from run to run."""
    def forward(status, category, message) -> None:
        if target[0] is not None:
            target[0]._on_message(None, name, status, category, message)
    return forward


# The variables whose start value a new instance holds and a reset instance is given again: what the FMI
# standard lets the master set between instantiation and initialization (inputs, fixed and tunable parameters).
RESETTABLE_CAUSALITIES = ("input", "parameter")


def reset_start_values(table: dict) -> dict:
    """Variable name -> declared start value, for every input and (fixed or tunable) parameter that declares one:
    what a reset instance is given again, whatever its fmi2Reset kept (issue 25: a third-party FMU whose reset kept
    its inputs leaked one scenario's values into the next scenario's run in the same worker)."""
    return {name: info.start for name, info in table.items()
            if info.causality in RESETTABLE_CAUSALITIES and info.variability != "constant"
            and info.start is not None and info.type != "Binary"}


def _reset(kept: Kept, table: dict) -> bool:
    """fmi2Reset / fmi3Reset, every log category off (as fmi2Instantiate with loggingOn = False left it), then
    every start value of reset_start_values(table) set again, so that the reset instance holds what a new one
    does even if the FMU's reset keeps what the previous run set; True if every call returned OK. Their messages
    go nowhere: a failed reset only means a new instance."""
    slave, prefix = kept.slave, f"fmi{kept.version}"
    target, kept.log_target[0] = kept.log_target[0], None
    try:
        with fmu_log.redirected(None):
            if function(slave, f"{prefix}Reset")(slave.component) != OK or \
                    function(slave, f"{prefix}SetDebugLogging")(slave.component, False, 0, None) != OK:
                return False
            for key, (vrs, vals) in _grouped(reset_start_values(table), table, kept.version).items():
                getattr(slave, f"set{key}")(vrs, vals)  # raises fmi1.FMICallException on a status > warning
            return True
    except Exception:  # e.g. a library without the function, a start value the FMU refuses
        return False
    finally:
        kept.log_target[0] = target


def _grouped(values: dict, table: dict, version: int) -> dict[str, tuple[list[int], list]]:
    """Values by variable name -> {set function suffix: (value references, values)}. FMI 2.0: the base type's
    fmi2Set<T>; FMI 3.0: the kind's fmi3Set<T> (Enumeration -> Int64)."""
    groups: dict[str, tuple[list[int], list]] = {}
    for name, value in values.items():
        info = table[name]
        key = BASE_TYPE[info.type] if version < 3 else FMI3_KINDS.get(info.kind, (None, info.type))[1]
        vrs, vals = groups.setdefault(key, ([], []))
        vrs.append(info.vr)
        vals.append(value)
    return groups


def _set_parameters(log: FmuLog, rt: LoadedInstance, params: dict, table: dict, t0: float) -> None:
    for key, (vrs, vals) in _grouped(params, table, rt.fmi_version).items():
        call(log, rt.name, t0, f"{rt.prefix}Set{key}", getattr(rt.slave, f"set{key}"), vrs, vals)


def terminate(instances: list, log: FmuLog, t: float) -> None:
    """fmi2Terminate every instance; a status worse than fmi2Warning is a SimulationError."""
    for rt in instances:
        st = function(rt.slave, "fmi1TerminateSlave" if rt.fmi_version == 1 else f"{rt.prefix}Terminate")(rt.c)
        if st > WARNING:
            raise log.failure(rt.name, f"{rt.prefix}Terminate", t, st)


def release(instances: list[LoadedInstance], cache: InstanceCache | None) -> None:
    """After a run: keep each instance in `cache` for the next run of the worker (a run that ended
    "complete" only: its instances are all terminated without error), or free it and drop its library
    reference, whatever state it is in (cache None)."""
    for rt in instances:
        if cache is not None and rt.kept is not None:
            cache.keep(rt.kept)
        else:
            free_slave(rt.slave, rt.fmi_version)
