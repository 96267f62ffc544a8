"""Loading and instantiating the FMUs of a run: each FMU library stays loaded, with its fmi2 functions'
ctypes signatures, for the process (FMU2SlaveCached); an instance is instantiated from the cached
extraction (vsj_cosim.fmus.unzipped), set up and given its parameters."""
from __future__ import annotations

import ctypes
from typing import Any, Callable

from fmpy import fmi1, fmi2

from . import fmus
from .fmu_log import FmuLog
from .scenario import Scenario
from .value_store import BASE

STATUS_CATEGORIES = ("logStatusWarning", "logStatusError", "logStatusDiscard", "logStatusFatal")


class _Library:
    """One FMU shared library, held open for the life of the process, and its fmi2 functions with
    fmpy's ctypes signatures, looked up on first use (a run calls about a dozen of the ~35).

    Holding the library open means a run does not unload and reload it (dlclose/dlopen and symbol
    lookups, about 0.1 ms per instance): the instances' own dlopen/dlclose only count references.
    Static data in a library (FMI 2.0 FMUs keep their state in the instance) therefore lives on from
    one run to the next in the same process, as it already did between the instances of one run."""

    def __init__(self, path: str, signatures: dict[str, tuple]):
        self.dll = ctypes.CDLL(path)
        self.functions = _LazyFunctions(self.dll, signatures)


class _LazyFunctions(dict):
    def __init__(self, dll, signatures: dict[str, tuple]):
        super().__init__()
        self.dll, self.signatures = dll, signatures

    def __missing__(self, name: str):
        argnames, argtypes, restype = self.signatures[name]  # KeyError for a name fmpy does not know
        c_fun = getattr(self.dll, name)
        c_fun.argnames, c_fun.argtypes, c_fun.restype = argnames, argtypes, restype
        self[name] = c_fun
        return c_fun


_LIBRARIES: dict[str, _Library] = {}


class FMU2SlaveCached(fmi2.FMU2Slave):
    """fmpy's FMU2Slave, with the ctypes signatures of its fmi2 functions worked out once per process
    and its library's functions shared by every instance of that library (see _Library).

    fmpy derives the signatures for every new slave from the Python signatures of its ~35 fmi2*
    methods (inspect.getmembers + inspect.signature) and looks every function up in the library,
    about 1 ms per instance. The first slave of the process does exactly that; later ones reuse the
    (argnames, argtypes, restype) it found, which is all fmpy's derivation produces. (A library
    lacking an fmi2 function therefore fails when that function is first called, not at load; the
    class name must start with "FMU2": fmpy picks the function prefix from it.)"""

    _signatures: dict[str, tuple] | None = None

    def _loadFunctions(self) -> None:
        cls = type(self)
        if cls._signatures is None:
            super()._loadFunctions()
            cls._signatures = {name: (f.argnames, f.argtypes, f.restype) for name, f in self._functions.items()}
        path = self.dll._name
        lib = _LIBRARIES.get(path)
        if lib is None:
            lib = _LIBRARIES[path] = _Library(path, cls._signatures)
        # Same loaded object, same handle: freeLibrary's dlclose still drops this instance's reference.
        self.dll = lib.dll
        self._functions = lib.functions


class LoadedInstance:
    """One instantiated FMU with its prebuilt per-step calls (vsj_cosim.value_store.prebuild_calls)."""

    def __init__(self, name: str, slave: fmi2.FMU2Slave):
        self.name = name
        self.slave = slave
        self.c = slave.component
        self.do_step = slave._functions["fmi2DoStep"]
        self.setters: list[tuple] = []   # (fn, c, vr, n, buf, store, idx, view)
        self.getters: list[tuple] = []   # (fn, c, vr, n, buf)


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
        raise log.failure(inst, "fmi2Instantiate", t0, fmi2.fmi2Error) from None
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
        key = "String" if info.type == "String" else BASE[info.type]
        vrs, vals = groups.setdefault(key, ([], []))
        vrs.append(info.vr)
        vals.append(value)
    setters = {"Real": rt.slave.setReal, "Integer": rt.slave.setInteger, "Boolean": rt.slave.setBoolean,
               "String": rt.slave.setString}
    for key, (vrs, vals) in groups.items():
        call(log, rt.name, t0, f"fmi2Set{key}", setters[key], vrs, vals)


def terminate(instances: list[LoadedInstance], log: FmuLog, t: float) -> None:
    """fmi2Terminate every instance; a status worse than fmi2Warning is a SimulationError."""
    for rt in instances:
        st = rt.slave._functions["fmi2Terminate"](rt.c)
        if st > fmi2.fmi2Warning:
            raise log.failure(rt.name, "fmi2Terminate", t, st)


def free(instances: list[LoadedInstance]) -> None:
    """Free every instance and drop its library reference, whatever state it is in."""
    for rt in instances:
        try:
            rt.slave._functions["fmi2FreeInstance"](rt.c)
            rt.slave.freeLibrary()
        except Exception:
            pass

