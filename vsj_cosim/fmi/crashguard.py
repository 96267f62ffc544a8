"""The crash report of a process that runs third-party FMUs (crashguard.c): armed in an isolated run's child
(vsj_cosim.master.isolated), it writes the fatal signal, the shared objects on the call stack and the rows
recorded so far to a file before the process dies, for the parent to read. Built once per source version into
the per-user cache, like the logger proxy; without a C compiler, arm() returns False (the crash is then still
reported by the parent, without the instance and the rows)."""
from __future__ import annotations

import ctypes
import functools
import os
import struct
from dataclasses import dataclass
from pathlib import Path

from ..fmubuild.toolchain import CompileFailed, any_compiler, cached_library

HERE = Path(__file__).resolve().parent
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]
MAX_OBJECTS, PATH_BYTES, MAX_REGIONS = 16, 1024, 4  # as crashguard.c
_HEADER = struct.Struct(f"=8siid{MAX_REGIONS}Q{MAX_OBJECTS * PATH_BYTES}s")


@dataclass(frozen=True)
class Report:
    """What the dying process wrote: signal (0: exit() was called), the shared objects of its call stack (frame
    order, each once), the time the run had reached, and the bytes of each record array registered (by slot;
    empty where none was)."""
    signal: int
    objects: tuple[str, ...]
    time: float
    regions: tuple[bytes, ...]

    @property
    def record(self) -> bytes:
        """The compiled loop's record (slot 0)."""
        return self.regions[0]


@functools.lru_cache(maxsize=1)
def _library() -> ctypes.CDLL | None:
    from ..resources import cache_dir  # noqa: PLC0415

    cc = any_compiler()
    if cc is None:
        return None
    source = HERE / "crashguard.c"
    try:
        lib = ctypes.CDLL(str(cached_library(cache_dir("crashguard"), "crashguard", cc, FLAGS, source, [],
                                             [source.read_bytes()])))
    except (CompileFailed, OSError):
        return None
    lib.vsj_guard_arm.argtypes = [ctypes.c_int]
    lib.vsj_guard_record.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t]
    lib.vsj_guard_time.argtypes = [ctypes.c_double]
    lib.vsj_guard_report_size.restype = ctypes.c_size_t
    if lib.vsj_guard_report_size() != _HEADER.size:  # a layout this module does not read
        return None
    return lib


def available() -> bool:
    """Whether the guard can be armed here (compiling it on first use): call in the parent, before forking."""
    return _library() is not None


def arm(fd: int) -> bool:
    """From now on a fatal signal or an exit() in this process writes a report to fd; False if not possible."""
    lib = _library()
    return lib is not None and lib.vsj_guard_arm(fd) == 0


def record(address: int, size: int, slot: int = 0) -> None:
    """A record array (its address and size in bytes) a report appends: slot 0 the compiled loop's, 1 .. 3 the
    Python loop's per type."""
    lib = _library()
    if lib is not None:
        lib.vsj_guard_record(slot, address, size)


def reached(t: float) -> None:
    lib = _library()
    if lib is not None:
        lib.vsj_guard_time(t)


def disarm() -> None:
    lib = _library()
    if lib is not None:
        lib.vsj_guard_disarm()


def read_report(fd: int) -> Report | None:
    """The report written to fd (from its start), or None when none was written."""
    size = os.fstat(fd).st_size
    if size < _HEADER.size:
        return None
    with os.fdopen(os.dup(fd), "rb") as f:
        f.seek(0)
        magic, sig, n, t, *sizes, names = _HEADER.unpack(f.read(_HEADER.size))
        if magic != b"VSJCRSH1":
            return None
        if sum(sizes) > size - _HEADER.size:  # cut off (the disk filled up while it was written): no rows
            regions = (b"",) * MAX_REGIONS
        else:
            regions = tuple(f.read(b) for b in sizes)
    objects = tuple(names[i * PATH_BYTES:(i + 1) * PATH_BYTES].split(b"\0", 1)[0].decode(errors="replace")
                    for i in range(max(0, min(n, MAX_OBJECTS))))
    return Report(sig, objects, t, regions)
