"""results.csv: one row per recorded communication point, units in the header, every value exact.

Reals are written as the shortest decimal that reads back to the same double (Python's repr without a
trailing ".0"), so the file shows bit-for-bit agreement (issue 12) and `float(text)` recovers the
recorded array exactly; Integer and Boolean columns as integers. The text comes from the compiled
formatter (vsj_cosim.output.csvfmt; docs/performance.md, "Writing results", has its cost) in chunks of rows;
without a C compiler the same text is formatted in Python. String columns are CSV-quoted.
"""
from __future__ import annotations

import csv
import ctypes
import io
import os
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from . import csvfmt
from .atomic import atomic_open

if TYPE_CHECKING:
    from ..master.run import Result

CHUNK_ROWS = 8192
_KINDS = {np.dtype(np.float64): csvfmt.REAL, np.dtype(np.int32): csvfmt.INT32, np.dtype(np.int64): csvfmt.INT64,
          np.dtype(np.bool_): csvfmt.BOOL}


def header(result: Result) -> str:
    return header_of(list(result.values), result.units)


def header_of(names: list[str], units: dict[str, str]) -> str:
    # quoted where CSV needs it: a unit or name with a comma (FMI 2.0 names such as a[1,2]) split its column
    # (tests/fuzz/writers_fuzz.py)
    return ",".join(["time [s]"] + [_quoted(f"{n} [{units.get(n) or '-'}]") for n in names]) + "\n"


def _quoted(text: str) -> str:
    """text as one CSV field: quoted if it holds a comma, a quote or a line break (csv.writer's rule with a
    line terminator of \r\n, so that a line break inside a value is always quoted)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\r\n").writerow([text])
    return buf.getvalue()[:-2]


def columns(result: Result, first_row: int = 0) -> list[np.ndarray]:
    """time, then each recorded column from `first_row` on, contiguous; Real columns of other float types as
    float64. (The master's columns are views into its record: only the rows asked for are copied.)"""
    out = [np.ascontiguousarray(result.time[first_row:], dtype=np.float64)]
    for values in result.values.values():
        a = np.asarray(values)[first_row:]
        if a.dtype.kind == "f" and a.dtype != np.float64:
            a = a.astype(np.float64)
        elif a.dtype.kind in "iu" and a.dtype not in _KINDS and a.dtype != np.uint64:
            a = a.astype(np.int64)  # exact for every integer type but uint64, which Python formats
        out.append(np.ascontiguousarray(a))
    return out


def write_csv(path: Path, result: Result, progress: Callable[[float], None] | None = None) -> None:
    """Write results.csv atomically; progress(fraction done) after every chunk of rows."""
    cols = columns(result)
    lib = csvfmt.load() if all(c.dtype in _KINDS for c in cols) else None
    with atomic_open(path, "wb") as fh:
        fh.write(header(result).encode())
        if lib is not None:
            _write_compiled(fh, lib, cols, progress)
        else:
            _write_python(fh, cols, progress)


def _write_compiled(fh, lib, cols: list[np.ndarray], progress) -> None:
    n = len(cols[0])
    pointers = (ctypes.c_void_p * len(cols))(*[c.ctypes.data for c in cols])
    kinds = (ctypes.c_int * len(cols))(*[_KINDS[c.dtype] for c in cols])
    capacity = CHUNK_ROWS * (len(cols) * csvfmt.MAX_FIELD + 1)
    buf = ctypes.create_string_buffer(capacity)
    view = memoryview(buf).cast("B")
    for row0 in range(0, n, CHUNK_ROWS):
        row1 = min(row0 + CHUNK_ROWS, n)
        written = lib.csvfmt_rows(pointers, kinds, len(cols), row0, row1, buf, capacity)
        if written < 0:
            raise RuntimeError("csvfmt_rows: buffer too small")  # cannot happen: capacity is the bound
        fh.write(view[:written])
        if progress is not None:
            progress(row1 / n)


# While streaming, the written part is synced to disk every this many bytes: the atomic rename at the end
# must wait for the whole file to be on disk, and 40 MB of dirty pages made that wait 0.05-0.1 s.
SYNC_BYTES = 8 << 20


class StreamingCsv:
    """results.csv written while the compiled loop steps: feed(record, n) (the loop's watcher thread
    calls it, vsj_cosim.master.run.run_scenario's `stream`) formats the rows not yet written of the
    first n, on that thread (the formatter releases the GIL, so it runs beside the stepping);
    finish(result) writes the rest and puts the file in place. The text is write_csv's byte for byte:
    the record holds Integer and Boolean values as exact doubles, which format as the same digits.
    finish() checks the streamed rows against the result and rewrites the file if they differ."""

    def __init__(self, path: Path, names: list[str], units: dict[str, str], start_time: float, step: float):
        self.path, self.names, self.start_time, self.step = Path(path), names, start_time, step
        self.lib = csvfmt.load()
        self.rows = 0
        self.unsynced = 0  # bytes written since the last fdatasync
        self.record: np.ndarray | None = None
        self._ctx = atomic_open(self.path, "wb")
        self.fh = self._ctx.__enter__()
        self.fh.write(header_of(names, units).encode())

    def feed(self, record: np.ndarray, n_complete: int) -> None:
        if self.lib is None or n_complete <= self.rows:
            return
        self.record = record
        for row0 in range(self.rows, n_complete, CHUNK_ROWS):
            row1 = min(row0 + CHUNK_ROWS, n_complete)
            time = self.start_time + np.arange(row0, row1, dtype=np.float64) * self.step  # as Result.time
            block = np.ascontiguousarray(record[row0:row1].T)
            before = self.fh.tell()
            _write_compiled(self.fh, self.lib, [time, *block], None)
            self.unsynced += self.fh.tell() - before
            self.rows = row1
        if self.unsynced >= SYNC_BYTES:  # on this (the watcher's) thread, so that the fsync at the end is short
            self.fh.flush()
            os.fdatasync(self.fh.fileno())
            self.unsynced = 0

    def finish(self, result: Result, progress: Callable[[float], None] | None = None) -> None:
        """The remaining rows from the result (all of them if the streamed ones do not match it)."""
        n = self.rows
        if n and not self._matches(result, n):
            self.fh.seek(0)
            self.fh.truncate()
            self.fh.write(header(result).encode())
            n = 0
        cols = columns(result, n)
        if len(cols[0]):
            lib = csvfmt.load() if all(c.dtype in _KINDS for c in cols) else None
            if lib is not None:
                _write_compiled(self.fh, lib, cols, progress)
            else:
                _write_python(self.fh, cols, progress)
        self._ctx.__exit__(None, None, None)

    def _matches(self, result: Result, n: int) -> bool:
        """Whether the result still holds the streamed rows, checked on 1024 rows spread over them and
        the last one (enough to catch a result decimated, reordered or cut after the loop)."""
        if len(result.time) < n or list(result.values) != self.names or self.record is None:
            return False
        rows = np.unique(np.linspace(0, n - 1, 1024).astype(np.intp))
        if not np.array_equal(result.time[rows], self.start_time + rows.astype(np.float64) * self.step):
            return False
        return all(np.array_equal(np.asarray(v[rows], dtype=np.float64), self.record[rows, j], equal_nan=True)
                   for j, v in enumerate(result.values.values()))

    def abort(self) -> None:
        """No file: the temporary one is removed."""
        error = RuntimeError("results.csv abandoned")
        try:
            self._ctx.__exit__(RuntimeError, error, None)
        except RuntimeError:
            pass


def format_value(v) -> str:
    """One value as the compiled formatter writes it (its reference, and the fallback)."""
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        text = repr(float(v))
        return text[:-2] if text.endswith(".0") else text
    if v == "":
        return ""  # csv.writer would write "" for a row of one empty field
    return _quoted(v)  # a line break in a String value is quoted too: unquoted it ended the row


def _write_python(fh, cols: list[np.ndarray], progress) -> None:
    n = len(cols[0])
    for row0 in range(0, n, CHUNK_ROWS):
        row1 = min(row0 + CHUNK_ROWS, n)
        texts = [[format_value(v) for v in c[row0:row1].tolist()] for c in cols]
        fh.write("".join(",".join(row) + "\n" for row in zip(*texts)).encode())
        if progress is not None:
            progress(row1 / n)


def read_csv(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str]]:
    """Inverse of write_csv for numeric columns: (time, values as float64, units)."""
    lines = Path(path).read_text().splitlines()
    head = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2) if len(lines) > 1 else np.zeros((0, len(head)))
    values, units = {}, {}
    for j, h in enumerate(head[1:], start=1):
        name, _, unit = h.rpartition(" [")
        values[name] = data[:, j]
        unit = unit.rstrip("]")
        units[name] = "" if unit == "-" else unit
    return data[:, 0], values, units
