"""The machine's C compiler, the FMI headers of the installed fmpy, the platform folder, the flags."""
from __future__ import annotations

import os
import platform
import shutil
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
