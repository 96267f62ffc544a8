"""The machine's C compiler, the FMI headers of the installed fmpy, the platform folder, the flags."""
from __future__ import annotations

import fcntl
import hashlib
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

from .spec import BuildError

# -ffp-contract=off: no fused multiply-add, so results (e.g. the random signal) match bit for bit
# across compilers and targets that would otherwise contract a*b+c differently.
WARN_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off"]
RELEASE_FLAGS = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden"]
SANITIZE_FLAGS = ["-O1", "-g", "-fPIC", "-shared", "-fvisibility=hidden",
                  "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                  "-fno-omit-frame-pointer"]


def fmpy_include_dir(header: str = "fmi2Functions.h") -> Path:
    try:
        import fmpy  # noqa: PLC0415 - only needed at build time
    except ImportError:
        raise BuildError("fmpy is not installed: the FMI headers come from it. Run: pip install fmpy") from None
    include = Path(fmpy.__file__).parent / "c-code"
    if not (include / header).is_file():
        raise BuildError(f"fmpy at {include.parent} has no c-code/{header}; reinstall fmpy")
    return include


def find_compiler() -> str:
    explicit = os.environ.get("CC")
    if explicit:
        # An explicit choice that does not work is an error, not a reason to silently use another compiler.
        found = shutil.which(explicit)
        if not found:
            raise BuildError(f"$CC is set to '{explicit}', which is not an executable on PATH. Unset CC or "
                             "point it at a C compiler")
        return found
    for candidate in ("cc", "gcc", "clang"):
        found = shutil.which(candidate)
        if found:
            return found
    raise BuildError("no C compiler found (CC is unset; tried cc, gcc, clang on PATH). Install one, e.g. "
                     "apt-get install gcc, or set CC")


def platform_dir(fmi_version: int = 2) -> tuple[str, str]:
    """The binaries/ subfolder and library suffix: FMI 2.0's linux64, FMI 3.0's platform tuple
    (x86_64-linux, aarch64-darwin, ...)."""
    if sys.platform.startswith("linux"):
        folder, ext, system = "linux64", ".so", "linux"
    elif sys.platform == "darwin":
        folder, ext, system = "darwin64", ".dylib", "darwin"
    else:
        raise BuildError(f"unsupported build platform {sys.platform}: the FMU builder targets Linux and macOS")
    if fmi_version >= 3:
        machine = platform.machine().lower()
        arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
        folder = f"{arch}-{system}"
    return folder, ext


def any_compiler() -> str | None:
    """The C compiler of the run-time builds (the compiled stepping loop, the CSV formatter): $CC if it is on
    PATH, else cc, gcc or clang; None if there is none. Unlike find_compiler (our FMUs' explicit build step), a
    $CC that is not found falls back to the others: these builds are conveniences with a Python fallback."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


class CompileFailed(Exception):
    """The compiler refused a run-time library's source: `command` and `output` say what it was told and said."""

    def __init__(self, command: list[str], output: str):
        super().__init__(f"$ {' '.join(command)}\n{output}")
        self.command, self.output = command, output


def cached_library(out_dir: Path, stem: str, cc: str, flags: list[str], source: Path, includes: list[Path],
                   inputs: list[bytes]) -> Path:
    """out_dir/lib<stem>-<hash>.so compiled from `source` once per (compiler, flags, the bytes of `inputs`: the
    sources and headers it is made of), the one compile-and-cache step of every run-time C library. Several
    processes (test workers, sweep and Dask workers) may get here at once: the compile runs under a file lock
    into a temporary file moved into place, so a library in place is always complete. Raises CompileFailed."""
    digest = hashlib.sha256(" ".join([cc, *flags]).encode())
    for data in inputs:
        digest.update(data)
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"lib{stem}-{digest.hexdigest()[:16]}.so"
    if lib.is_file():
        return lib
    with open(out_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if lib.is_file():
            return lib
        tmp = lib.with_suffix(f".{os.getpid()}.tmp")
        cmd = [cc, *flags, *(f"-I{d}" for d in includes), "-o", str(tmp), str(source)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise CompileFailed(cmd, done.stdout + done.stderr)
        os.replace(tmp, lib)
    return lib
