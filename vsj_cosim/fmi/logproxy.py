"""The FMI 2.0 logger of the master (logproxy.c): it formats an FMU's printf-style message in C, since ctypes
cannot pass variadic arguments to Python, and never formats a message holding %n (which writes through a
pointer the FMU did not pass: fmpy's own proxy crashed the master on it). Built once per source version into
the per-user cache, like the compiled loop; without a C compiler, install() returns False and the caller falls
back to fmpy's proxy."""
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
