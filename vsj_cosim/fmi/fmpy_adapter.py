"""The one place that touches fmpy's private internals (FMU2Slave._loadFunctions, ._functions, .dll and
the CDLL's ._name). fmpy is pinned in pyproject.toml to the versions tested against; if an upgrade
changes these internals, this module is what to adapt.

function(slave, name) gives the ctypes function of an fmi2 call (with fmpy's signature) without
fmpy's Python wrapper and call logger; function_address(slave, name) its address for the compiled
stepper."""
from __future__ import annotations

import ctypes

import fmpy

from fmpy import fmi1, fmi2, fmi3


def function(slave: fmi2.FMU2Slave, name: str):
    """The ctypes function `name` (e.g. "fmi2DoStep") of an instantiated slave's library."""
    return slave._functions[name]


def symbol(slave, name: str) -> str:
    """The library symbol of an FMI function: FMI 1.0 prefixes the model identifier ("lag1_fmiDoStep")."""
    if name.startswith("fmi1"):
        return f"{slave.modelIdentifier}_fmi{name[4:]}"
    return name


def function_address(slave: fmi2.FMU2Slave, name: str) -> int:
    """The address of `name` in the slave's library; ValueError if it is not there."""
    address = ctypes.cast(getattr(slave.dll, symbol(slave, name)), ctypes.c_void_p).value
    if not address:
        raise ValueError(f"{name} not found in {getattr(slave, 'modelIdentifier', slave)}'s library")
    return address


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


class _CachedFunctions:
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
            super()._loadFunctions()  # type: ignore[misc]
            cls._signatures = {name: (f.argnames, f.argtypes, f.restype) for name, f in self._functions.items()}
        path = self.dll._name
        lib = _LIBRARIES.get(path)
        if lib is None:
            lib = _LIBRARIES[path] = _Library(path, cls._signatures)
        # Same loaded object, same handle: freeLibrary's dlclose still drops this instance's reference.
        self.dll = lib.dll
        self._functions = lib.functions


class FMU2SlaveCached(_CachedFunctions, fmi2.FMU2Slave):
    __doc__ = _CachedFunctions.__doc__
    _signatures = None


class FMU3SlaveCached(_CachedFunctions, fmi3.FMU3Slave):
    """fmpy's FMU3Slave with the same per-process caching (fmi3 functions; the name starts with "FMU3")."""
    _signatures = None


# The FMI 1.0 functions that return a string; every other fmi1 function returns an fmi1Status (or nothing).
FMI1_STRING_FUNCTIONS = {"fmi1GetVersion", "fmi1GetTypesPlatform", "fmi1GetModelTypesPlatform"}


def fix_fmi1_status_types(slave: fmi1.FMU1Slave) -> None:
    """fmpy (0.3.x) declares fmi1InitializeSlave, fmi1DoStep, fmi1CancelStep, fmi1Get*Status and the input/output
    derivative functions as returning fmi1String: an fmi1OK (0) comes back as None (so fmpy never checks the status)
    and any other status as a char pointer 0x1..0x4, which ctypes reads (strlen) and the master dies of SIGSEGV
    (a failing FMI 1.0 FMU's message was never shown: issue 25). Each is given its fmi1Status (int) result."""
    for name, fn in slave._functions.items():
        if name.startswith("fmi1") and name not in FMI1_STRING_FUNCTIONS and fn.restype is ctypes.c_char_p:
            fn.restype = ctypes.c_int


def fmi1_callbacks(on_message, name: bytes = b""):
    """fmi1CallbackFunctions whose logger calls on_message(instance name, status, category, message) (bytes): the
    C proxy of fmi/logproxy.c, which formats the message with its arguments (fmpy declares the logger without
    them, so a ctypes logger sees the format only); without a C compiler, that ctypes logger."""
    from .logproxy import fmi1_logger  # noqa: PLC0415 - compiles the proxy on first use

    callbacks = fmi1.fmi1CallbackFunctions()
    address = fmi1_logger(name, on_message)
    if address is not None:
        callbacks.logger = ctypes.cast(address, fmi1.fmi1CallbackLoggerTYPE)
    else:
        callbacks.logger = fmi1.fmi1CallbackLoggerTYPE(lambda _c, name, status, category, message:
                                                       on_message(name, status, category, message))
    callbacks.allocateMemory = fmi1.fmi1CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi1.fmi1CallbackFreeMemoryTYPE(fmpy.free)
    callbacks.stepFinished = None
    return callbacks


def fmi3_log_callback(on_message):
    """A ctypes fmi3LogMessageCallback calling on_message(status, category, message) (bytes)."""
    return fmi3.fmi3LogMessageCallback(lambda _env, status, category, message: on_message(status, category, message))
