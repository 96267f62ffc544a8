"""PNG plots of a run (or of a sweep, one curve per combination), titled with the paper's figure."""
from __future__ import annotations

import re
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .atomic import write_png  # noqa: E402
from ..master.run import Result  # noqa: E402
from ..system.scenario import PlotSpec  # noqa: E402
from .units import convert  # noqa: E402


def file_name(spec: PlotSpec, index: int) -> str:
    stem = f"fig{spec.figure}_" if spec.figure else f"plot{index + 1}_"
    return stem + re.sub(r"[^A-Za-z0-9]+", "_", spec.title).strip("_").lower()[:60] + ".png"


def _title(spec: PlotSpec, scenario_name: str) -> str:
    fig = f"Fig. {spec.figure} (paper): " if spec.figure else ""
    return "\n".join(textwrap.wrap(f"{fig}{spec.title}", 75)) + f"\nscenario {scenario_name}"


def _unit_of(spec: PlotSpec, result: Result, ref: str) -> str:
    """A series without a declared unit (VSJSignal.y) takes the unit of the plot's other series."""
    return result.units.get(ref, "") or next((result.units[r] for r in spec.series if result.units.get(r)), "")


def plot_run(spec: PlotSpec, result: Result, scenario_name: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    units = set()
    for i, ref in enumerate(spec.series):
        y, unit = convert(np.asarray(result.values[ref], dtype=float), _unit_of(spec, result, ref), spec.display_unit)
        units.add(unit)
        label = spec.labels[i] if spec.labels else ref
        ax.plot(result.time, y, label=label, lw=1.4 if i == 0 else 1.1, ls="-" if i == 0 else "--")
    _finish(ax, spec, units)
    if not result.complete:
        ax.text(0.5, 0.5, "RUN FAILED - partial results", transform=ax.transAxes, ha="center", color="red",
                fontsize=14, alpha=0.6)
    ax.set_title(_title(spec, scenario_name))
    write_png(fig, path)


def plot_sweep(spec: PlotSpec, runs: list[tuple[str, Result]], scenario_name: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    units = set()
    for label, result in runs:
        for i, ref in enumerate(spec.series):
            y, unit = convert(np.asarray(result.values[ref], dtype=float), _unit_of(spec, result, ref),
                              spec.display_unit)
            units.add(unit)
            name = label if len(spec.series) == 1 else f"{label}: {spec.labels[i] if spec.labels else ref}"
            ax.plot(result.time, y, label=name, lw=0.9, alpha=0.9)
    _finish(ax, spec, units)
    ax.set_title(_title(spec, scenario_name))
    write_png(fig, path)


def _finish(ax, spec: PlotSpec, units: set[str]) -> None:
    ax.set_xlabel("time [s]")
    # a series without a declared unit (e.g. VSJSignal.y) takes the unit of the others
    unit = " / ".join(sorted(u for u in units if u)) or "1"
    ax.set_ylabel(f"{spec.ylabel} [{unit}]" if spec.ylabel else f"[{unit}]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
