"""Compile fastloop.c into a shared library with the machine's C compiler (once per source version)."""
from __future__ import annotations

import os
from pathlib import Path

from ...fmubuild.toolchain import CompileFailed, any_compiler, cached_library

HERE = Path(__file__).resolve().parent
SOURCES = [HERE / "fastloop.c", HERE / "fastloop.h"]
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]


class FastLoopBuildError(RuntimeError):
    """The compiled loop could not be built (no compiler, no fmpy headers, compile error)."""


def build_dir() -> Path:
    """fastloop/ in the per-user cache, or $VSJ_FASTLOOP_DIR."""
    override = os.environ.get("VSJ_FASTLOOP_DIR")
    if override:
        return Path(override)
    from ...resources import cache_dir

    return cache_dir("fastloop")


def fmi_include_dir() -> Path:
    import fmpy  # noqa: PLC0415 - the headers ship with fmpy

    include = Path(fmpy.__file__).parent / "c-code"
    if not (include / "fmi2FunctionTypes.h").is_file():
        raise FastLoopBuildError(f"{include} has no fmi2FunctionTypes.h: reinstall fmpy")
    return include


def compiler() -> str:
    cc = any_compiler()
    if cc is None:
        raise FastLoopBuildError("no C compiler found (tried $CC, cc, gcc, clang); e.g. apt-get install gcc")
    return cc


def library_path() -> Path:
    """Path of the shared library, compiled first if the sources (or compiler) changed."""
    cc = compiler()
    include = fmi_include_dir()
    inputs = [src.read_bytes() for src in SOURCES]
    inputs += [(include / h).read_bytes() for h in ("fmi1Functions.h", "fmi2FunctionTypes.h", "fmi3FunctionTypes.h")]
    try:
        return cached_library(build_dir(), "fastloop", cc, FLAGS, HERE / "fastloop.c", [HERE, include], inputs)
    except CompileFailed as exc:
        raise FastLoopBuildError(f"compiling fastloop failed:\n{exc}") from None
