"""The FMI 2.0 and FMI 1.0 loggers of the master (logproxy.c): they format an FMU's printf-style message in C, since ctypes
cannot pass variadic arguments to Python, and never formats a message holding %n (which writes through a
pointer the FMU did not pass: fmpy's own proxy crashed the master on it). Built once per source version into
the per-user cache, like the compiled loop; without a C compiler, install() returns False and the caller falls
back to fmpy's proxy (FMI 2.0) or to a logger that shows the format only (FMI 1.0, as fmpy declares it)."""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path

from fmpy import fmi2

from ..fmubuild.toolchain import CompileFailed, any_compiler, cached_library

HERE = Path(__file__).resolve().parent
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]
# What logproxy.c forwards: (target, instance name, status, category, formatted text).
FORWARD = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


# What the FMI 1.0 proxy forwards: (instance name, status, category, formatted text).
FORWARD1 = ctypes.CFUNCTYPE(None, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class _Proxy(ctypes.Structure):
    _fields_ = [("forward", FORWARD), ("target", ctypes.c_void_p)]


@functools.lru_cache(maxsize=1)
def _library() -> ctypes.CDLL | None:
    import fmpy  # noqa: PLC0415 - the FMI headers ship with fmpy

    from ..resources import cache_dir  # noqa: PLC0415

    cc = any_compiler()
    include = Path(fmpy.__file__).parent / "c-code"
    if cc is None or not (include / "fmi2FunctionTypes.h").is_file():
        return None
    source = HERE / "logproxy.c"
    inputs = [source.read_bytes(), (include / "fmi2FunctionTypes.h").read_bytes()]
    try:
        return ctypes.CDLL(str(cached_library(cache_dir("logproxy"), "logproxy", cc, FLAGS, source, [include],
                                              inputs)))
    except (CompileFailed, OSError):
        return None


# One proxy for the process: an FMU may keep the callbacks' logger and environment beyond the run that made it
# (instances are kept for the next combination), so they must never be freed. `forward` routes to the active run.
_PROXY: list[_Proxy] = []


def install(callbacks: fmi2.fmi2CallbackFunctions, forward) -> bool:
    """Point callbacks.logger at the C proxy, which formats the message and calls forward(env, name, status,
    category, message) with bytes (env is None); False where the proxy cannot be built."""
    lib = _library()
    if lib is None:
        return False
    if not _PROXY:
        _PROXY.append(_Proxy(FORWARD(lambda _t, name, status, category, text: forward(None, name, status, category,
                                                                                     text)), None))
    lib.vsj_log_proxy_address.restype = ctypes.c_void_p
    callbacks.logger = ctypes.cast(lib.vsj_log_proxy_address(), fmi2.fmi2CallbackLoggerTYPE)
    callbacks.componentEnvironment = ctypes.cast(ctypes.pointer(_PROXY[0]), ctypes.c_void_p)
    return True


# FMI 1.0: instance name -> on_message(name, status, category, text) of the instance made last under that name.
# The forward callback and the routes live as long as the process, as an FMU may log while it is kept.
_FMI1_ROUTES: dict[bytes, object] = {}
_FMI1_FORWARD: list = []


def _forward1(name, status, category, text) -> None:
    route = _FMI1_ROUTES.get(name or b"")
    if route is not None:
        route(name, status, category, text)


def fmi1_logger(name: bytes, on_message):
    """The address of the C FMI 1.0 logger (to be cast to fmpy's fmi1CallbackLoggerTYPE), routing the messages
    of instance `name` to on_message(name, status, category, text) (bytes); None where it cannot be built."""
    lib = _library()
    if lib is None:
        return None
    if not _FMI1_FORWARD:
        _FMI1_FORWARD.append(FORWARD1(_forward1))
        lib.vsj_log1_set_forward.argtypes = [FORWARD1]
        lib.vsj_log1_set_forward(_FMI1_FORWARD[0])
    _FMI1_ROUTES[name] = on_message
    lib.vsj_log1_proxy_address.restype = ctypes.c_void_p
    return lib.vsj_log1_proxy_address()
