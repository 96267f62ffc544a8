"""The compiled CSV formatter (csvfmt.c): result columns as text, every double as the shortest decimal
that reads back to it (Python's repr without a trailing ".0").

Compiled on first use into csvfmt/ in the per-user cache with the machine's C compiler, as the compiled
stepping loop is; `load()` returns None (and `why_not()` says why) when it cannot be built, and the
CSV writer then formats the same text in Python (vsj_cosim.output.csv_writer.format_value), slower.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

from ...fmubuild.toolchain import CompileFailed, any_compiler, cached_library

HERE = Path(__file__).resolve().parent
SOURCES = [HERE / "csvfmt.c", HERE / "csvfmt.h"]
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O3", "-fPIC", "-shared"]
REAL, INT32, INT64, BOOL = 0, 1, 2, 3
MAX_FIELD = 25  # characters per value at most (csvfmt.h)

_LIB: list = []  # [] = not tried; [CDLL] or [reason it is unavailable]


def _library_path() -> Path:
    from ...resources import cache_dir  # noqa: PLC0415

    cc = any_compiler()
    if cc is None:
        raise OSError("no C compiler found (tried $CC, cc, gcc, clang)")
    try:
        return cached_library(cache_dir("csvfmt"), "csvfmt", cc, FLAGS, HERE / "csvfmt.c", [HERE],
                              [src.read_bytes() for src in SOURCES])
    except CompileFailed as exc:
        raise OSError(f"compiling csvfmt failed: {exc.output.strip().splitlines()[:1]}") from None


def load() -> ctypes.CDLL | None:
    """The formatter library, compiled first if needed; None if that is not possible."""
    if not _LIB:
        try:
            lib = ctypes.CDLL(str(_library_path()))
            lib.csvfmt_rows.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int), ctypes.c_int,
                                        ctypes.c_long, ctypes.c_long, ctypes.c_char_p, ctypes.c_size_t]
            lib.csvfmt_rows.restype = ctypes.c_long
            lib.csvfmt_double.argtypes = [ctypes.c_double, ctypes.c_char_p]
            lib.csvfmt_double.restype = ctypes.c_size_t
            _LIB.append(lib)
        except OSError as exc:
            _LIB.append(str(exc) or type(exc).__name__)
    return _LIB[0] if not isinstance(_LIB[0], str) else None


def why_not() -> str:
    """Why load() returned None ("" if it did not)."""
    return _LIB[0] if _LIB and isinstance(_LIB[0], str) else ""


def format_double(lib: ctypes.CDLL, value: float) -> str:
    """One value through the C formatter (for the tests, which compare it with repr)."""
    buf = ctypes.create_string_buffer(MAX_FIELD + 1)
    n = lib.csvfmt_double(value, buf)
    return buf.raw[:n].decode("ascii")
