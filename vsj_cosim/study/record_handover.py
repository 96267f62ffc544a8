"""Handing a pool worker's record to the parent through a file in /dev/shm instead of the pool's pipe.

A 2 s run at 0.1 ms records about 1.9 MB. Through the pipe it is pickled (protocol 4 copies every array
twice), written, read and unpickled: 4-7 ms of CPU a combination, more than issue 20's 15 % of a 30 ms
run. Here the worker writes the numeric columns once into a tmpfs file and sends only their layout; the
parent maps the file copy-on-write (MAP_PRIVATE: the arrays are writable and a write never reaches the
file) and unlinks it at once, so the pages live exactly as long as the arrays do. String and other
object columns still go through the pipe with the rest of the result.

Nothing here is required: without a writable /dev/shm, or if the file cannot be written (tmpfs full),
the worker returns the result as before. A parent that dies between a worker's write and its own
unlink leaves a file named for it; `remove_leftovers` at the sweep's end takes those of its sweep.
"""
from __future__ import annotations

import dataclasses
import glob
import mmap
import os
import uuid
from typing import NamedTuple

import numpy as np

from ..result import RunResult

SHM = "/dev/shm"


class Shipped(NamedTuple):
    """A record in a tmpfs file: its path, (name, dtype, count) of each numeric column in file order
    ("time" first), the names of all recorded columns in the result's order, and the result with the
    numeric columns left out."""
    path: str
    layout: list[tuple[str, str, int]]
    names: list[str]
    rest: RunResult


def stem(token: int) -> str:
    """The path prefix of one sweep's files: this (the parent's) pid and the sweep's token."""
    return os.path.join(SHM, f"vsj-cosim-record-{os.getpid()}-{token}-")


def _numeric(a: np.ndarray) -> bool:
    return a.dtype.kind in "biuf" and a.ndim == 1


def ship(result: RunResult, path_stem: str) -> Shipped | RunResult:
    """In the worker: the result's numeric columns into a new file path_stem + a unique suffix; the result
    itself when that cannot be done."""
    if not os.path.isdir(SHM) or result.time is None:
        return result
    columns = [("time", np.ascontiguousarray(result.time))]
    columns += [(n, np.ascontiguousarray(v)) for n, v in result.values.items() if _numeric(v)]
    path = path_stem + uuid.uuid4().hex
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except OSError:
        return result
    try:
        with os.fdopen(fd, "wb", buffering=0) as f:
            for _, a in columns:
                view = memoryview(a).cast("B")
                while view:  # a short write (a signal, a nearly full tmpfs) goes on where it stopped
                    view = view[f.write(view):]
    except OSError:
        try:
            os.unlink(path)
        except OSError:
            pass
        return result
    rest = dataclasses.replace(result, time=None,
                               values={n: v for n, v in result.values.items() if not _numeric(v)})
    return Shipped(path, [(n, a.dtype.str, a.shape[0]) for n, a in columns], list(result.values), rest)


def land(shipped: Shipped) -> RunResult:
    """In the parent: the result again, its numeric columns views of the mapped (and already unlinked)
    file, in the worker's column order."""
    fd = os.open(shipped.path, os.O_RDONLY)
    try:
        size = os.fstat(fd).st_size
        mapped = (mmap.mmap(fd, size, flags=mmap.MAP_PRIVATE, prot=mmap.PROT_READ | mmap.PROT_WRITE)
                  if size else bytearray())
    finally:
        os.close(fd)
        os.unlink(shipped.path)
    arrays, offset = {}, 0
    for name, dtype, count in shipped.layout:
        arrays[name] = np.frombuffer(mapped, dtype=dtype, count=count, offset=offset)
        offset += arrays[name].nbytes
    values = {n: arrays[n] if n in arrays else shipped.rest.values[n] for n in shipped.names}
    return dataclasses.replace(shipped.rest, time=arrays["time"], values=values)


def remove_leftovers(path_stem: str) -> None:
    """The files of one sweep that no parent landed (a sweep stopped between a worker's write and the
    parent's read)."""
    for path in glob.glob(glob.escape(path_stem) + "*"):
        try:
            os.unlink(path)
        except OSError:
            pass
