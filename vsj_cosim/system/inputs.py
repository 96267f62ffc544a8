"""Input tables (`inputs = "file.csv"` in an instance's table): reading and checking the CSV, and the value of
every column at the communication points, by fmpy.simulate_fmu's conventions (fmpy/simulation.py, Input):

- continuous Reals are interpolated linearly between rows, w0 = (t1 - t) / (t1 - t0), w1 = 1 - w0,
  v = w0 v0 + w1 v1 (the same floating-point operations, so the same doubles); at a time that two rows share
  (a discontinuity) the value after it;
- discrete Reals, Integers, Enumerations and Booleans hold the value of the last row at or before t;
- before the first row the first values, after the last row the last values.

The values given before step k are those at t_k (the value after an event at t_k); the value set in
initialization mode is the one at start_time before any event there, as fmpy sets them. fmpy also inserts
extra communication points at input events for FMUs that can handle a variable step; the master's grid is
fixed, so an event between two communication points takes effect at the next one."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..fmi.types import INT_STORE_RANGE, base_type
from ..fmi.variables import VariableInfo
from .checks import int_range


@dataclass
class InputTable:
    path: Path
    time: np.ndarray                       # (rows,), non-decreasing
    columns: dict[str, np.ndarray]         # variable name -> (rows,) float64 (Integer/Boolean as exact values)
    continuous: dict[str, bool]            # variable name -> interpolated linearly (else held)

    def at(self, name: str, t: float, after_event: bool) -> float:
        return _value(self.time, self.columns[name], t, self.continuous[name], after_event)

    def samples(self, name: str, start: float, step: float, n_steps: int) -> tuple[float, np.ndarray]:
        """(the value set in initialization mode, the values set before steps 0 .. n_steps - 1)."""
        init = self.at(name, start, after_event=False)
        return init, np.array([self.at(name, start + k * step, True) for k in range(n_steps)], dtype=np.float64)


def _value(t: np.ndarray, v: np.ndarray, time: float, continuous: bool, after_event: bool) -> float:
    n = t.size
    if n < 2:
        return float(v[0])
    i0 = int(np.searchsorted(t, time))
    if i0 == 0:
        return float(v[0])
    if i0 == n:
        return float(v[-1])
    if not continuous:
        i = i0 - 1
        if after_event:
            while i + 1 < n and (t[i + 1] < time or math.isclose(time, t[i + 1])):
                i += 1
        return float(v[i])
    if math.isclose(time, t[i0]) and i0 < n - 1 and math.isclose(t[i0], t[i0 + 1]):
        if after_event:  # the value after the discontinuity
            while i0 < n - 1 and math.isclose(t[i0], t[i0 + 1]):
                i0 += 1
        return float(v[i0])
    i0 -= 1
    t0, t1 = t[i0], t[i0 + 1]
    w0 = (t1 - time) / (t1 - t0)
    w1 = 1 - w0
    return float(w0 * v[i0] + w1 * v[i0 + 1])


# An input table is read whole into memory (about 20 times its size as Python numbers): larger files are refused
# before reading rather than exhausting the machine.
MAX_TABLE_BYTES = 64 * 2 ** 20


def _integer(s: str) -> int:
    """An integer cell: plain digits, or a float notation with an integral value ("1e3"); ValueError else."""
    try:
        return int(s)
    except ValueError:
        f = float(s)  # ValueError for text
        if not math.isfinite(f) or f != int(f):
            raise ValueError from None
        return int(f)


def _cell(text: str, info: VariableInfo, path: Path, where: str) -> float:
    kind = "Enumeration" if info.type == "Enumeration" else base_type(info.type)
    s = text.strip()
    if kind in ("Integer", "Enumeration"):
        try:
            value = _integer(s)
        except ValueError:
            raise ScenarioError(path, where, f"'{info.name}' is {info.type}: expected an integer, got {text!r}") \
                from None
        own = int_range(info.type)  # the variable's type; the master carries every integer as a 32-bit C int
        lo, hi = max(own[0], INT_STORE_RANGE[0]), min(own[1], INT_STORE_RANGE[1])
        if not lo <= value <= hi:
            limit = "" if (lo, hi) == own else " (the master carries integers as 32-bit C ints)"
            raise ScenarioError(path, where, f"'{info.name}' is {info.type}: {value} is outside [{lo}, {hi}]{limit}")
        return float(value)
    try:
        if kind == "Real":
            value = float(s)
            if not math.isfinite(value):
                raise ValueError
            return value
        if kind == "Boolean":
            if s.lower() in ("true", "1", "1.0"):
                return 1.0
            if s.lower() in ("false", "0", "0.0"):
                return 0.0
            raise ValueError
    except ValueError:
        pass
    expected = {"Real": "a finite number", "Boolean": "true, false, 1 or 0",
                "Integer": "an integer", "Enumeration": "an integer"}.get(kind, kind)
    raise ScenarioError(path, where, f"'{info.name}' is {info.type}: expected {expected}, got {text!r}")


def read_input_table(path: Path, instance: str, table: dict[str, VariableInfo], driven: set[str]) -> InputTable:
    """The checked table; ScenarioError naming the CSV file, row and column for anything wrong.
    `driven`: the instance's inputs that a connection sets (a table column may not drive them too)."""
    try:
        found = path.is_file()
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot use the path of instance '{instance}''s inputs: {exc.strerror}") from None
    if not found:
        raise ScenarioError(path, "", f"no such input table (inputs of instance '{instance}')")
    size = path.stat().st_size
    if size > MAX_TABLE_BYTES:
        raise ScenarioError(path, "", f"the input table of instance '{instance}' is {size / 2 ** 20:.0f} MiB, more "
                            f"than the limit of {MAX_TABLE_BYTES / 2 ** 20:.0f} MiB (it is read whole into memory): "
                            "thin it out, or split the run")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not a UTF-8 text file (inputs of instance '{instance}'): {exc}") from None
    except csv.Error as exc:
        raise ScenarioError(path, "", f"not a readable CSV file (inputs of instance '{instance}'): {exc}") from None
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read the input table of instance '{instance}': {exc.strerror}") from None
    if not rows:
        raise ScenarioError(path, "row 1", "empty input table: expected a header `time,<input>,...`")
    header = [h.strip() for h in rows[0]]
    time_name, _, time_unit = header[0].partition(" [")
    if time_name != "time":
        raise ScenarioError(path, "row 1, column 1", f"the first column must be 'time', got {header[0]!r}")
    if time_unit.rstrip("]").strip() not in ("", "s"):
        raise ScenarioError(path, "row 1, column 1", f"time must be in seconds ('time' or 'time [s]'), got "
                            f"{header[0]!r}: convert the column")
    infos: list[VariableInfo] = []
    for j, h in enumerate(header[1:], start=2):
        name, _, unit = h.partition(" [")
        unit = unit.rstrip("]").strip() if unit else None
        where = f"row 1, column {j} ('{name}')"
        info = table.get(name)
        if info is None or info.causality != "input":
            what = "no such variable" if info is None else f"'{name}' is {info.causality}, not an input"
            raise ScenarioError(path, where, f"instance '{instance}': {what}")
        if base_type(info.type) not in ("Real", "Integer", "Boolean"):
            raise ScenarioError(path, where, f"'{name}' is {info.type}: input tables drive Real, Integer, "
                                "Boolean and Enumeration inputs")
        if name in driven:
            raise ScenarioError(path, where, f"'{instance}.{name}' is already driven by a connection")
        if unit not in (None, "", "-") and unit != info.unit:
            declared = f"is in '{info.unit}'" if info.unit else "declares no unit"
            raise ScenarioError(path, where, f"unit mismatch: the column is in '{unit}' but '{name}' {declared}")
        if name in [i.name for i in infos]:
            raise ScenarioError(path, where, f"'{name}' has two columns")
        infos.append(info)
    time = []
    values: list[list[float]] = [[] for _ in infos]
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ScenarioError(path, f"row {r}", f"expected {len(header)} values, got {len(row)}")
        try:
            t = float(row[0])
        except ValueError:
            t = math.nan
        if not math.isfinite(t):
            raise ScenarioError(path, f"row {r}, column 1 ('time')", f"expected a finite number, got {row[0]!r}")
        if time and t < time[-1]:
            raise ScenarioError(path, f"row {r}, column 1 ('time')", f"time {t!r} is before the previous row's "
                                f"{time[-1]!r}: time must not decrease")
        time.append(t)
        for j, info in enumerate(infos):
            values[j].append(_cell(row[j + 1], info, path, f"row {r}, column {j + 2} ('{info.name}')"))
    if not time:
        raise ScenarioError(path, "row 2", "the table has a header but no rows")
    return InputTable(path, np.array(time), {i.name: np.array(v) for i, v in zip(infos, values)},
                      {i.name: base_type(i.type) == "Real" and i.variability not in ("discrete", "tunable")
                       for i in infos})
