"""PNG plots of a run (or of a sweep, one curve per combination, or one panel each), titled with the paper's
figure they correspond to; tracking errors over time; the recorded saturation flags shaded on every figure."""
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
from .plot_specs import TrackingErrorSpec  # noqa: E402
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
    # "As the paper's Fig. 19a": the figure is ours, drawn as the paper's is, not the paper's own
    fig = f"As the paper's Fig. {spec.figure}: " if spec.figure else ""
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
    if spec.layout == "panels" and len(spec.series) > 1:
        return _plot_run_panels(spec, result, scenario_name, path, combination)
    fig, ax = plt.subplots(figsize=FIGSIZE)
    units = set()
    if isinstance(spec, TrackingErrorSpec):
        units.add(_tracking_error(ax, spec, result, spec.labels[0] if spec.labels else spec.series[0]))
    else:
        for i, ref in enumerate(spec.series):
            y, unit = _series(spec, result, ref)
            units.add(unit)
            label = spec.labels[i] if spec.labels else ref
            ax.plot(result.time, y, label=label, lw=1.4 if i == 0 else 1.1, ls="-" if i == 0 else "--")
    mark_saturation(ax, result)
    _finish(ax, spec, units)
    if not result.complete:
        _failed(ax)
    ax.set_title(_title(spec, scenario_name, combination), y=1.0)  # y given: no search for top-axis ticks
    _write(fig, ax, path)


def _failed(ax) -> None:
    ax.text(0.5, 0.5, "RUN FAILED - partial results", transform=ax.transAxes, ha="center", color="red",
            fontsize=14, alpha=0.6)


def _tracking_error(ax, spec: TrackingErrorSpec, result: Result, label: str, **style) -> str:
    """|y - r| / |r| in % over time. From the plot's samples: the decimation keeps, per slice of the run, the
    samples where y or r peaks, so the curve is exact at every drawn sample, but a peak of the error between
    them may be drawn lower than it was (the metric itself uses every sample)."""
    t = np.asarray(result.time, dtype=float)
    y = np.asarray(result.values[spec.series[0]], dtype=float)
    r = np.asarray(result.values[spec.reference], dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = 100.0 * np.abs(y - r) / np.abs(r)
    ax.plot(t, e, label=label, lw=style.pop("lw", 1.2), **style)
    if spec.from_time is not None and spec.from_time > t[0]:
        ax.axvspan(t[0], spec.from_time, color="0.85", alpha=0.5, lw=0,
                   label=f"before from_time = {spec.from_time:g} s (not in the metric)")
    return "%"


# one colour per flag, the same on every figure: the drive's envelope red, the controller's limit orange
SATURATION_COLORS = ("tab:red", "tab:orange", "tab:purple", "tab:brown")


def mark_saturation(ax, result: Result, flags: list[str] | None = None) -> None:
    """Shade the time spans where a recorded saturation flag is true (held to the next sample, as the
    master records a value per communication point); a flag that is never true adds nothing."""
    names = flags if flags is not None else [r for r in result.values if r.rsplit(".", 1)[-1].endswith("saturated")]
    t = np.asarray(result.time, dtype=float)
    for ref, color in zip(names, SATURATION_COLORS * 4):
        if ref not in result.values:
            continue
        on = np.asarray(result.values[ref], dtype=float) > 0.5
        if not on.any():
            continue
        share = 100.0 * float(np.mean(on))
        ax.fill_between(t, 0, on.astype(float), step="post", transform=ax.get_xaxis_transform(), color=color,
                        alpha=0.2, lw=0, label=f"{ref} true ({share:.3g} % of the drawn samples)")


def _plot_run_panels(spec: PlotSpec, result: Result, scenario_name: str, path: Path, combination: str) -> None:
    """One panel per series, time shared (an FMU's outputs, which have units of their own)."""
    n = len(spec.series)
    fig, axes = plt.subplots(n, 1, figsize=(FIGSIZE[0], 1.0 + 1.35 * n), sharex=True, squeeze=False,
                             layout="constrained")
    for i, (ax, ref) in enumerate(zip(axes[:, 0], spec.series)):
        y, unit = _series(spec, result, ref)
        if not result.units.get(ref):  # a panel of its own: no other series' unit to take (Booleans, counters)
            unit = "1"
        ax.plot(result.time, y, lw=1.1, label=spec.labels[i] if spec.labels else ref)
        mark_saturation(ax, result)
        ax.set_ylabel(f"[{unit}]", fontsize=8)
        ax.set_title(spec.labels[i] if spec.labels else ref, fontsize=8, loc="left", y=1.0)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if not result.complete:
        _failed(axes[0, 0])
    fig.suptitle(_title(spec, scenario_name, combination), fontsize=10)
    _write_constrained(fig, path)


def _write_constrained(fig, path: Path) -> None:
    """A figure of several panels: constrained layout from the start (the fixed margins are for one axes)."""
    try:
        png = _encode(fig)
    finally:
        plt.close(fig)
    write_bytes(path, png)


def _common_series(spec: PlotSpec, runs: list[tuple[str, Result]]) -> set[str]:
    """Series equal in every combination (a reference the sweep does not change): drawn once."""
    if len(runs) < 2:
        return set()
    first = runs[0][1]
    return {ref for ref in spec.series
            if all(len(r.time) == len(first.time) and np.array_equal(r.values[ref], first.values[ref])
                   for _l, r in runs[1:])}


def plot_sweep(spec: PlotSpec, runs: list[tuple[str, Result]], scenario_name: str, path: Path) -> None:
    """Every combination's curves overlaid (a series common to all of them appears once in the legend), or
    with layout = "panels" one panel per combination on shared axes."""
    if spec.layout == "panels" and len(runs) > 1:
        return _plot_sweep_panels(spec, runs, scenario_name, path)
    fig, ax = plt.subplots(figsize=FIGSIZE)
    units = set()
    if isinstance(spec, TrackingErrorSpec):
        for label, result in runs:
            units.add(_tracking_error(ax, spec, result, label, lw=0.9, alpha=0.9))
        _finish(ax, spec, units)
        ax.set_title(_title(spec, scenario_name), y=1.0)
        return _write(fig, ax, path)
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


def _plot_sweep_panels(spec: PlotSpec, runs: list[tuple[str, Result]], scenario_name: str, path: Path) -> None:
    """One panel per combination, x and y shared so that amplitudes compare at a glance (Fig. 16's four
    oscillations, overlaid, hide one another)."""
    n = len(runs)
    cols = 2 if n > 1 else 1
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(FIGSIZE[0] * (1.0 if cols == 1 else 1.3), 1.2 + 2.0 * rows),
                             sharex=True, sharey=True, squeeze=False, layout="constrained")
    units: set[str] = set()
    for ax, (label, result) in zip(axes.flat, runs):
        for i, ref in enumerate(spec.series):
            if isinstance(spec, TrackingErrorSpec):
                units.add(_tracking_error(ax, spec, result, spec.labels[0] if spec.labels else ref))
                continue
            y, unit = _series(spec, result, ref)
            units.add(unit)
            ax.plot(result.time, y, lw=1.1, ls="-" if i == 0 else "--", label=spec.labels[i] if spec.labels else ref)
        mark_saturation(ax, result)
        ax.set_title(label, fontsize=9, y=1.0)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    quantity = _quantity(spec, units)
    for ax in axes[:, 0]:
        ax.set_ylabel(quantity, fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if len(spec.series) > 1 or axes.flat[0].get_legend_handles_labels()[0][1:]:
        axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(_title(spec, scenario_name), fontsize=10)
    _write_constrained(fig, path)


def _quantity(spec: PlotSpec, units: set[str]) -> str:
    # a series without a declared unit (e.g. VSJSignal.y) takes the unit of the others
    unit = " / ".join(sorted(u for u in units if u)) or "1"
    quantity = spec.ylabel or ""
    if spec.normalize:
        quantity = f"{quantity} normalised to the step of {spec.normalize}".strip()
    elif spec.subtract_ramp:
        quantity = f"{quantity} minus {spec.subtract_ramp:g} t".strip()
    return f"{quantity} [{unit}]" if quantity else f"[{unit}]"


def _finish(ax, spec: PlotSpec, units: set[str]) -> None:
    ax.set_xlabel("time [s]")
    ax.set_ylabel(_quantity(spec, units))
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
