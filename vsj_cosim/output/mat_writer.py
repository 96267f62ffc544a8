"""results.mat (MATLAB 5 format, via scipy.io.savemat) for MATLAB and Simulink users.

Variables, every signal as a column vector (n x 1):
    time                  the communication points [s]
    <instance>.<var>      one struct per instance, a field per recorded variable (plant.psi)
    units.<instance>.<var>  each signal's unit as text ('' if it has none)
    data                  [time, signal 1, signal 2, ...] as one double matrix: the form Simulink's
                          From Workspace block reads (numeric signals only: a String variable is a cell
                          array of char in its instance's struct)
    columns, column_units cell arrays naming data's columns ('time', 'plant.psi', ...) and their units
Names that MATLAB does not accept as identifiers (dots inside an FMU's variable names, leading digits)
are changed into ones it does: every other character becomes '_', a leading non-letter gets 'x'
before it; an instance whose name clashes with one of the variables above gets a trailing '_'.
"""
from __future__ import annotations

import io
import keyword
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .atomic import atomic_open

if TYPE_CHECKING:
    from ..master.run import Result

RESERVED = {"time", "units", "data", "columns", "column_units"}
MATLAB_KEYWORDS = {"break", "case", "catch", "classdef", "continue", "else", "elseif", "end", "for", "function",
                   "global", "if", "otherwise", "parfor", "persistent", "return", "spmd", "switch", "try", "while"}
MAX_NAME = 63  # MATLAB's namelengthmax


def identifier(name: str) -> str:
    """A MATLAB identifier for `name`: letters, digits and '_', starting with a letter, at most 63 long."""
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not out or not out[0].isalpha():
        out = "x" + out
    if out in MATLAB_KEYWORDS or keyword.iskeyword(out):
        out += "_"
    return out[:MAX_NAME]


def _unique(name: str, taken: set[str]) -> str:
    base, n = name, 2
    while name in taken:
        name = f"{base[:MAX_NAME - len(str(n)) - 1]}_{n}"
        n += 1
    taken.add(name)
    return name


def _is_text(a: np.ndarray) -> bool:
    return a.dtype == object or a.dtype.kind in "US"


def variables(result: Result) -> dict:
    """The MAT file's variables (see the module docstring)."""
    structs: dict[str, dict] = {}
    unit_structs: dict[str, dict] = {}
    top_names: dict[str, str] = {}
    taken_top = set(RESERVED)
    field_taken: dict[str, set[str]] = {}
    for ref, values in result.values.items():
        inst, _dot, var = ref.partition(".")
        if inst not in top_names:
            top_names[inst] = _unique(identifier(inst) + ("_" if identifier(inst) in RESERVED else ""), taken_top)
            field_taken[inst] = set()
        top = top_names[inst]
        field = _unique(identifier(var or "value"), field_taken[inst])
        a = np.asarray(values)
        if _is_text(a):  # a String variable: an n x 1 cell array of char (MATLAB's form for text per row)
            cells_of = np.empty((len(a), 1), dtype=object)
            cells_of[:, 0] = [str(v) for v in a]
            a = cells_of
        structs.setdefault(top, {})[field] = a.astype(np.uint8) if a.dtype == np.bool_ else a
        unit_structs.setdefault(top, {})[field] = result.units.get(ref, "")
    refs = [r for r in result.values if not _is_text(np.asarray(result.values[r]))]  # data: numbers only
    data = np.column_stack([np.asarray(result.time, dtype=np.float64)]
                           + [np.asarray(result.values[r], dtype=np.float64) for r in refs]) \
        if len(result.time) else np.zeros((0, len(refs) + 1))
    cells = np.empty((1, len(refs) + 1), dtype=object)
    cells[0, :] = ["time", *refs]
    unit_cells = np.empty((1, len(refs) + 1), dtype=object)
    unit_cells[0, :] = ["s", *[result.units.get(r, "") for r in refs]]
    return {"time": np.asarray(result.time, dtype=np.float64), **structs, "units": unit_structs, "data": data,
            "columns": cells, "column_units": unit_cells}


HEADER_TEXT = 116  # bytes of descriptive text at the start of a MAT 5 file


def write_mat(path: Path, result: Result) -> None:
    """Write results.mat atomically. scipy puts the creation time into the file's descriptive header;
    it is replaced by a fixed text, so the same run always gives the same bytes (as results.csv)."""
    from scipy.io import savemat  # noqa: PLC0415 - only when MAT output is asked for

    buf = io.BytesIO()
    savemat(buf, variables(result), format="5", oned_as="column", do_compression=False, long_field_names=True)
    data = buf.getbuffer()
    header = "MATLAB 5.0 MAT-file, Platform: posix, written by vsj-cosim".ljust(HEADER_TEXT).encode("ascii")
    with atomic_open(path, "wb") as fh:
        fh.write(header)
        fh.write(data[HEADER_TEXT:])
