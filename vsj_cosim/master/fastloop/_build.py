"""Compile fastloop.c into a shared library with the machine's C compiler (once per source version)."""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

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
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)  # type: ignore[return-value]
    raise FastLoopBuildError("no C compiler found (tried $CC, cc, gcc, clang); e.g. apt-get install gcc")


def library_path() -> Path:
    """Path of the shared library, compiled first if the sources (or compiler) changed."""
    cc = compiler()
    include = fmi_include_dir()
    digest = hashlib.sha256()
    for src in SOURCES:
        digest.update(src.read_bytes())
    for header in ("fmi1Functions.h", "fmi2FunctionTypes.h", "fmi3FunctionTypes.h"):
        digest.update((include / header).read_bytes())
    digest.update(" ".join([cc, *FLAGS]).encode())
    out_dir = build_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"libfastloop-{digest.hexdigest()[:16]}.so"
    if lib.is_file():
        return lib
    # Several processes (test workers, Dask workers) may get here at once: compile under a lock.
    with open(out_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if lib.is_file():
            return lib
        tmp = lib.with_suffix(f".{os.getpid()}.tmp")
        cmd = [cc, *FLAGS, f"-I{HERE}", f"-I{include}", "-o", str(tmp), str(HERE / "fastloop.c")]
        result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            raise FastLoopBuildError(f"compiling fastloop failed:\n$ {' '.join(cmd)}\n{result.stdout}{result.stderr}")
        os.replace(tmp, lib)
    return lib
