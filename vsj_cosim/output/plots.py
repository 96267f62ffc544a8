"""PNG plots of a run (or of a sweep, one curve per combination), titled with the paper's figure."""
from __future__ import annotations

import io
import re
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .atomic import write_bytes  # noqa: E402
from ..master.run import Result  # noqa: E402
from ..system.scenario import PlotSpec  # noqa: E402
from ..units import convert  # noqa: E402


MAX_TITLE_CHARS = 60
FIGSIZE = (8.0, 4.5)       # inches
DPI = 110
# Fixed margins in inches (left, right, bottom, top before the title's lines): matplotlib's constrained
# layout measures every label with a second full draw, about 40 % of a figure's cost. A figure whose
# labels do not fit these margins (measured after the one draw) is drawn again with constrained layout.
MARGINS = (0.85, 0.2, 0.55, 0.12)
TITLE_LINE = 0.215         # inches per title line at the default 12 pt
# zlib level of the PNGs: with Pillow's default 6 the encoding took a third of a figure's time; level 3
# halves it for files about 10 % larger (the five figures of paper_sine: 0.54 s against 0.63 s, 561 kB
# against 515 kB, medians of 6 interleaved rounds)
PNG_COMPRESS_LEVEL = 3


def file_name(spec: PlotSpec, index: int) -> str:
    """fig<figure>_<title>.png: both reduced to letters, digits and `_` (a figure "1/../x" cannot name
    another folder), the title cut at a word boundary."""
    figure = re.sub(r"[^A-Za-z0-9]+", "_", spec.figure).strip("_").lower()
    stem = f"fig{figure}_" if figure else f"plot{index + 1}_"
    words = [w for w in re.split(r"[^A-Za-z0-9]+", spec.title.lower()) if w]
    title = ""
    for w in words:
        if len(title) + len(w) + bool(title) > MAX_TITLE_CHARS:
            break
        title = f"{title}_{w}" if title else w
    if not title and words:  # one word longer than the limit: cut it, there is no boundary to cut at
        title = words[0][:MAX_TITLE_CHARS]
    return f"{stem}{title}.png" if title else f"{stem.rstrip('_')}.png"


def file_names(specs: list[PlotSpec], taken: set[str] | frozenset[str] = frozenset()) -> list[str]:
    """One file name per plot; plots whose names coincide get a suffix _2, _3, ..."""
    from .resultset import unique_names  # noqa: PLC0415
    return unique_names([file_name(s, i) for i, s in enumerate(specs)], taken)


def _title(spec: PlotSpec, scenario_name: str, combination: str = "") -> str:
    fig = f"Fig. {spec.figure} (paper): " if spec.figure else ""
    where = f"scenario {scenario_name}" + (f", combination {combination}" if combination else "")
    return "\n".join(textwrap.wrap(f"{fig}{spec.title}", 75)) + f"\n{where}"


def _unit_of(spec: PlotSpec, result: Result, ref: str) -> str:
    """A series without a declared unit (VSJSignal.y) takes the unit of the plot's other series."""
    return result.units.get(ref, "") or next((result.units[r] for r in spec.series if result.units.get(r)), "")


def _series(spec: PlotSpec, result: Result, ref: str) -> tuple[np.ndarray, str]:
    """One curve as plotted: minus the ramp (subtract_ramp), or normalised to the step of the reference
    series (normalize: (y - r(t0)) / (r(end) - r(t0))), else in the display unit."""
    y = np.asarray(result.values[ref], dtype=float)
    unit = _unit_of(spec, result, ref)
    if spec.normalize:
        r = np.asarray(result.values[spec.normalize], dtype=float)
        height = r[-1] - r[0] if len(r) else 0.0
        if height == 0 or not np.isfinite(height):
            return y * np.nan, "1"
        return (y - r[0]) / height, "1"
    if spec.subtract_ramp:
        y = y - spec.subtract_ramp * (np.asarray(result.time) - result.time[0])
    return convert(y, unit, spec.display_unit)


def plot_run(spec: PlotSpec, result: Result, scenario_name: str, path: Path, combination: str = "") -> None:
    """The plot of one run; `combination` names the sweep combination it belongs to (in the title)."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    units = set()
    for i, ref in enumerate(spec.series):
        y, unit = _series(spec, result, ref)
        units.add(unit)
        label = spec.labels[i] if spec.labels else ref
        ax.plot(result.time, y, label=label, lw=1.4 if i == 0 else 1.1, ls="-" if i == 0 else "--")
    _finish(ax, spec, units)
    if not result.complete:
        ax.text(0.5, 0.5, "RUN FAILED - partial results", transform=ax.transAxes, ha="center", color="red",
                fontsize=14, alpha=0.6)
    ax.set_title(_title(spec, scenario_name, combination), y=1.0)  # y given: no search for top-axis ticks
    _write(fig, ax, path)


def _common_series(spec: PlotSpec, runs: list[tuple[str, Result]]) -> set[str]:
    """Series equal in every combination (a reference the sweep does not change): drawn once."""
    if len(runs) < 2:
        return set()
    first = runs[0][1]
    return {ref for ref in spec.series
            if all(len(r.time) == len(first.time) and np.array_equal(r.values[ref], first.values[ref])
                   for _l, r in runs[1:])}


def plot_sweep(spec: PlotSpec, runs: list[tuple[str, Result]], scenario_name: str, path: Path) -> None:
    """Every combination's curves overlaid; a series common to all of them appears once in the legend."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    units = set()
    common = _common_series(spec, runs) if len(spec.series) > 1 else set()
    for i, ref in enumerate(spec.series):
        name = spec.labels[i] if spec.labels else ref
        if ref in common:
            y, unit = _series(spec, runs[0][1], ref)
            units.add(unit)
            ax.plot(runs[0][1].time, y, label=f"{name} (all combinations)", lw=1.2, ls="--", color="0.3")
            continue
        for label, result in runs:
            y, unit = _series(spec, result, ref)
            units.add(unit)
            ax.plot(result.time, y, label=label if len(spec.series) == 1 else f"{label}: {name}", lw=0.9, alpha=0.9)
    _finish(ax, spec, units)
    ax.set_title(_title(spec, scenario_name), y=1.0)
    _write(fig, ax, path)


def _finish(ax, spec: PlotSpec, units: set[str]) -> None:
    ax.set_xlabel("time [s]")
    # a series without a declared unit (e.g. VSJSignal.y) takes the unit of the others
    unit = " / ".join(sorted(u for u in units if u)) or "1"
    quantity = spec.ylabel or ""
    if spec.normalize:
        quantity = f"{quantity} normalised to the step of {spec.normalize}".strip()
    elif spec.subtract_ramp:
        quantity = f"{quantity} minus {spec.subtract_ramp:g} t".strip()
    ax.set_ylabel(f"{quantity} [{unit}]" if quantity else f"[{unit}]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def warm_up() -> None:
    """Draw a small figure of the same kind to memory: the first figure a process draws also loads the
    fonts and fills matplotlib's text caches (about 60 ms). Called on a helper thread while a long run
    steps, so that this process and the plot helper it forks start warm."""
    fig, ax = plt.subplots(figsize=(2.0, 1.5))
    try:
        ax.plot([0.0, 1.0], [0.0, 1.0], label="x", ls="--")
        ax.set_title("Fig. 0\nscenario")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("[1]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        _encode(fig)
    finally:
        plt.close(fig)


def _write(fig, ax, path: Path) -> None:
    """Draw once with the fixed margins; again with constrained layout if a label does not fit them."""
    try:
        png = _png(fig, ax, constrained=False)
        if _overflows(fig, ax):
            png = _png(fig, ax, constrained=True)
    finally:
        plt.close(fig)  # pyplot keeps every open figure alive until closed
    write_bytes(path, png)


def _png(fig, ax, constrained: bool) -> bytes:
    if constrained:
        fig.set_layout_engine("constrained")
    else:
        (width, height), (left, right, bottom, top) = FIGSIZE, MARGINS
        top += TITLE_LINE * (ax.get_title().count("\n") + 1)
        fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height, top=1 - top / height)
    return _encode(fig)


def _encode(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return buf.getvalue()


def _overflows(fig, ax) -> bool:
    """Whether the title, an axis label or an axis' offset text drawn last lies (partly) outside the
    figure. matplotlib places each axis label beyond that axis' tick labels, so tick labels too wide for
    the margin push the label out. The extents come from the draw's layout cache: this costs little."""
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    for text in (ax.title, ax.xaxis.label, ax.yaxis.label, ax.yaxis.get_offset_text(), ax.xaxis.get_offset_text()):
        if not text.get_visible() or not text.get_text():
            continue
        ext = text.get_window_extent(renderer)
        if ext.x0 < box.x0 - 0.5 or ext.y0 < box.y0 - 0.5 or ext.x1 > box.x1 + 0.5 or ext.y1 > box.y1 + 0.5:
            return True
    return False
