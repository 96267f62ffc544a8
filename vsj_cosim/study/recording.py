"""A recording to fit a scenario to (`vsj-cosim fit --data FILE.csv`): reading the CSV and checking it
against the scenario.

Format: a header row, then one row per sample. The first column is `time` (or `time [s]`), strictly
increasing; every other column is a measured signal named as the variable it is compared with
(`plant.theta_R_meas`) or as `--match INST.VAR=COLUMN` names it, optionally with its unit in brackets
(`plant.theta_R_meas [rad]`), which must then be the variable's unit. Every cell a finite number.

Every problem raises ScenarioError naming the file, and the row and column where there is one.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..system.scenario import Scenario

# How close (as a fraction of the step) a recorded time must be to a communication point to count as on it.
GRID_TOLERANCE = 1e-6


@dataclass
class Recording:
    path: Path
    time: np.ndarray                 # (rows,), strictly increasing
    columns: dict[str, np.ndarray]   # column name (without the unit) -> (rows,)
    units: dict[str, str] = field(default_factory=dict)  # column name -> unit as written ("" if none)


@dataclass
class Grid:
    """Where the recording's times fall on a scenario's communication grid: `rows` (indices into the run's
    rows) when every time is a communication point, else None and the simulation is interpolated."""
    rows: np.ndarray | None
    note: str = ""


def read_recording(path: Path) -> Recording:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(path, "--data", "no such recording file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "--data", f"not a UTF-8 text file: {exc}") from None
    except (csv.Error, OSError) as exc:
        raise ScenarioError(path, "--data", f"not a readable CSV file: {exc}") from None
    if not rows:
        raise ScenarioError(path, "row 1", "empty recording: expected a header `time,<signal>,...`")
    names, units = [], {}
    for j, h in enumerate(rows[0], start=1):
        name, bracket, unit = h.strip().partition("[")
        name = name.strip()
        if bracket and not unit.rstrip().endswith("]"):
            raise ScenarioError(path, f"row 1, column {j}", f"bad header {h!r}: expected `name` or `name [unit]`")
        if not name:
            raise ScenarioError(path, f"row 1, column {j}", "empty column name")
        if name in names:
            raise ScenarioError(path, f"row 1, column {j} ('{name}')", "the column name is given twice")
        names.append(name)
        units[name] = unit.rstrip()[:-1].strip() if bracket else ""
    if names[0] != "time":
        raise ScenarioError(path, "row 1, column 1", f"the first column must be 'time', got {names[0]!r}")
    if units["time"] not in ("", "s"):
        raise ScenarioError(path, "row 1, column 1 ('time')", f"time must be in seconds (s), got '{units['time']}'")
    if len(names) < 2:
        raise ScenarioError(path, "row 1", "the recording has a time column but no signal")
    data = np.empty((len(rows) - 1, len(names)))
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise ScenarioError(path, f"row {r}", f"expected {len(names)} values, got {len(row)}")
        for j, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise ScenarioError(path, f"row {r}, column {j + 1} ('{names[j]}')",
                                    f"expected a finite number, got {cell.strip()!r}")
            data[r - 2, j] = value
    if data.shape[0] < 2:
        raise ScenarioError(path, "row 2", "the recording needs at least two rows")
    time = data[:, 0]
    bad = np.nonzero(np.diff(time) <= 0)[0]
    if bad.size:
        r = int(bad[0]) + 3  # the later of the two rows, counted from the header (row 1)
        raise ScenarioError(path, f"row {r}, column 1 ('time')", f"time {time[bad[0] + 1]!r} is not after the "
                            f"previous row's {time[bad[0]]!r}: times must increase strictly")
    return Recording(path, time, {n: data[:, j] for j, n in enumerate(names) if j}, {n: units[n] for n in names[1:]})


def check_columns(rec: Recording, sc: Scenario, pairs: list[tuple[str, str]], option: str) -> None:
    """Each (inst.var, column) pair: the column exists, the variable exists, and a unit given in the header
    is the variable's."""
    for key, column in pairs:
        if column not in rec.columns:
            raise ScenarioError(rec.path, f"{option} {key}", f"no column '{column}' in the recording (columns: "
                                f"{', '.join(rec.columns)})")
        inst, _dot, var = key.partition(".")
        if inst not in sc.system.instances or var not in sc.system.variables.get(inst, {}):
            raise ScenarioError(sc.path, f"{option} {key}", f"the scenario has no variable '{key}'")
        declared = sc.system.unit(key)
        given = rec.units.get(column, "")
        if given and given not in ("-",) and given != declared:
            raise ScenarioError(rec.path, f"column '{column}'", f"unit mismatch: the column is in '{given}' but "
                                f"'{key}' is in '{declared or 'no unit'}'")


def place_on_grid(rec: Recording, sc: Scenario) -> Grid:
    """The recording's times against the scenario's communication points t_k = start + k step."""
    t0, t1, h = sc.experiment.start_time, sc.experiment.stop_time, sc.experiment.step
    slack = GRID_TOLERANCE * h
    if rec.time[0] < t0 - slack or rec.time[-1] > t1 + slack:
        raise ScenarioError(rec.path, "column 'time'", f"the recording spans {rec.time[0]:g} .. {rec.time[-1]:g} s "
                            f"but the scenario runs {t0:g} .. {t1:g} s (set --stop-time, or trim the recording)")
    k = np.rint((rec.time - t0) / h)
    if np.all(np.abs(t0 + k * h - rec.time) <= slack):
        return Grid(k.astype(np.int64))
    return Grid(None, f"the recording's times are not all on the scenario's communication grid (step {h:g} s): "
                      "the simulation is interpolated linearly onto them")


def noise_scale(values: np.ndarray) -> float:
    """A robust estimate of the white measurement noise on a smooth signal sampled finely: the second
    difference of white noise of standard deviation s has standard deviation sqrt(6) s, while a smooth
    signal's is small; the median absolute deviation (/ 0.6745 for a normal distribution) ignores the few
    large second differences at steps and kinks. 0 when the signal is too regular to tell (quantized,
    noiseless)."""
    d2 = np.diff(values, 2)
    if d2.size == 0:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return mad / 0.6745 / math.sqrt(6.0)
