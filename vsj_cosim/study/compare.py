"""Cross-tool comparison: align an engine's samples with our master's and tabulate the differences.

Alignment accounts for the documented semantics, so that a difference means a real disagreement:
- samples are matched by communication point index k = round((t - t0) / h), not by float equality
  (ECOS and fmpy accumulate t += h, libcosim counts integer nanoseconds, we use t0 + k h);
- a recorded, connected input is sampled differently by different engines. Our master (and libcosim)
  record the value the FMU was given for the step that just ended (the source output at t_k-1);
  ECOS and fmpy.ssp record it after the transfer (the source output at t_k). Such columns are shifted
  by one step before comparing;
- samples an engine does not have (NaN: fmpy.ssp has no t0 row, libcosim no Boolean t0 sample) are
  skipped and counted.

The relative difference of a variable is max_k |a_k - b_k| / max_k max(|a_k|, |b_k|): normalised by
the variable's peak magnitude, so that zero crossings do not blow it up.
"""
from __future__ import annotations

import csv
import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..output.atomic import atomic_open, write_png
from ..interop.tools import EngineResult

MASTER_INPUT_SAMPLING = "before-transfer"


@dataclass
class VariableDiff:
    name: str
    max_abs: float
    max_rel: float
    scale: float          # peak magnitude used for max_rel
    t_at_max: float       # time of the largest absolute difference
    samples: int          # samples compared
    skipped: int          # samples the engine did not provide
    shifted: bool         # input column shifted by one step (sampling convention)
    first_over: tuple[float, float, float] | None = None  # (t, ours, engine's) where |a-b| first exceeds rtol*scale


@dataclass
class Comparison:
    engine: str
    version: str
    reference: str        # e.g. "vsj-cosim jacobi"
    same_algorithm: bool
    rows: list[VariableDiff]
    notes: list[str] = field(default_factory=list)

    @property
    def worst_rel(self) -> float:
        return max((r.max_rel for r in self.rows), default=0.0)

    @property
    def worst_abs(self) -> float:
        return max((r.max_abs for r in self.rows), default=0.0)


def _as_float(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=float)


def aligned(engine: EngineResult, t0: float, h: float, n_rows: int, connected_inputs: set[str]
            ) -> tuple[dict[str, np.ndarray], set[str]]:
    """The engine's values on our grid t0 + k h (k = 0..n_rows-1), NaN where it has no sample, with
    connected inputs converted to the master's sampling convention. Returns (values, shifted names)."""
    k = np.rint((np.asarray(engine.time, dtype=float) - t0) / h).astype(np.int64)
    off_grid = np.abs(np.asarray(engine.time) - (t0 + k * h)) > 1e-6 * h
    if np.any(off_grid):
        bad = np.asarray(engine.time)[off_grid][0]
        raise ValueError(f"{engine.engine} sampled at t = {bad!r}, which is not a communication point "
                         f"t0 + k*{h!r}")
    keep = (k >= 0) & (k < n_rows)
    out: dict[str, np.ndarray] = {}
    shifted: set[str] = set()
    for name, values in engine.values.items():
        col = np.full(n_rows, np.nan)
        col[k[keep]] = _as_float(values)[keep]
        if name in connected_inputs and engine.input_sampling != MASTER_INPUT_SAMPLING:
            # after-transfer sample at k-1 == the value used during step k-1 -> k
            col = np.concatenate([col[:1], col[:-1]])
            shifted.add(name)
        out[name] = col
    return out, shifted


def compare(ref_time: np.ndarray, ref_values: dict[str, np.ndarray], engine: EngineResult, *,
            t0: float, h: float, connected_inputs: set[str], reference: str, same_algorithm: bool,
            variables: list[str] | None = None, rtol: float | None = None) -> Comparison:
    n_rows = len(ref_time)
    eng, shifted = aligned(engine, t0, h, n_rows, connected_inputs)
    rows = []
    for name in variables or list(ref_values):
        if name not in eng:
            continue
        a = _as_float(ref_values[name])
        b = eng[name][:len(a)]
        valid = ~np.isnan(b) & ~np.isnan(a[:len(b)])
        if not np.any(valid):
            rows.append(VariableDiff(name, math.nan, math.nan, math.nan, math.nan, 0, len(b), name in shifted))
            continue
        diff = np.abs(a[:len(b)][valid] - b[valid])
        scale = float(max(np.max(np.abs(a[:len(b)][valid])), np.max(np.abs(b[valid]))))
        i = int(np.argmax(diff))
        max_abs = float(diff[i])
        max_rel = 0.0 if max_abs == 0 else (max_abs / scale if scale > 0 else math.inf)
        times = np.asarray(ref_time)[:len(b)][valid]
        first = None
        if rtol is not None and max_rel > rtol:
            k = int(np.argmax(diff > rtol * scale))
            first = (float(times[k]), float(a[:len(b)][valid][k]), float(b[valid][k]))
        rows.append(VariableDiff(name, max_abs, max_rel, scale, float(times[i]), int(valid.sum()),
                                 int((~valid).sum()), name in shifted, first))
    return Comparison(engine.engine, engine.version, reference, same_algorithm, rows, list(engine.notes))


def verdict(c: Comparison, rtol: float, sc, ref_values: dict[str, np.ndarray] | None = None) -> str:
    """"" when the comparison is within rtol; else where the engine first departs from our master (the
    earliest sample over rtol of any variable), and the likely cause when one is known."""
    over = [r for r in c.rows if r.first_over is not None]
    if not over:
        return ""
    first = min(over, key=lambda r: (r.first_over[0], -r.max_rel))
    t, ours, theirs = first.first_over
    worst = max(over, key=lambda r: r.max_rel)
    text = (f"{c.engine} disagrees with {c.reference} beyond --rtol {rtol:g}: first at t = {t:.6g} s on "
            f"{first.name} (ours {ours:.6g}, {c.engine} {theirs:.6g}); largest relative difference "
            f"{worst.max_rel:.3e} on {worst.name}")
    cause = likely_cause(sc, ref_values)
    return f"{text}. {cause}" if cause else text


def likely_cause(sc, ref_values: dict[str, np.ndarray] | None = None) -> str:
    """Connected inputs without a start value in the scenario: our master passes the sources' outputs to
    them during initialization; an engine that exchanges nothing then (fmpy.ssp) initializes the FMU on
    its own start value, and the runs differ from the first step on."""
    unset = []
    for conn in sc.system.connections:
        if conn.dst_variable in sc.system.instances[conn.dst_instance].parameters:
            continue
        info = sc.system.variables.get(conn.dst_instance, {}).get(conn.dst_variable)
        start = getattr(info, "start", None)
        source = ref_values.get(conn.src) if ref_values else None
        if source is not None and len(source) and isinstance(start, (int, float)) and \
                math.isclose(float(source[0]), float(start), rel_tol=1e-12, abs_tol=1e-300):
            continue  # the start value is what the source gives: no difference can come from it
        at_t0 = f", its source {conn.src} gives {float(source[0]):.6g} at t0" if source is not None and len(source) \
            else ""
        unset.append(f"{conn.dst} (FMU start value {start}{at_t0})")
    if not unset:
        return ""
    return ("Likely cause: the connected input(s) " + "; ".join(unset) + " have no start value in the scenario. "
            "Our master passes the sources' outputs to them during initialization; an engine that exchanges "
            "nothing then (fmpy.ssp) initializes the FMU on its start value. Set them in [instances.*].parameters "
            "to the values their sources give at the start")


def format_table(comparisons: list[Comparison]) -> str:
    """A Markdown table, one row per engine, reference and variable."""
    lines = ["| engine | reference | variable | max abs diff | max rel diff | at t [s] | samples | note |",
             "|---|---|---|---|---|---|---|---|"]
    for c in comparisons:
        for r in c.rows:
            note = []
            if r.shifted:
                note.append("input shifted 1 step")
            if r.skipped:
                note.append(f"{r.skipped} missing")
            lines.append(f"| {c.engine} | {c.reference} | {r.name} | {r.max_abs:.3e} | {r.max_rel:.3e} | "
                         f"{r.t_at_max:.4g} | {r.samples} | {', '.join(note)} |")
    return "\n".join(lines)


def format_summary(comparisons: list[Comparison]) -> str:
    out = []
    for c in comparisons:
        tag = "same algorithm" if c.same_algorithm else "DIFFERENT algorithm"
        worst = max(c.rows, key=lambda r: (r.max_rel if not math.isnan(r.max_rel) else -1), default=None)
        # One variable's figures together: its relative difference and the absolute one it comes from (issue 25:
        # the largest absolute difference of all, another variable's in another unit, was printed beside it).
        if worst is None:
            said = "no variable compared"
        else:
            said = (f"largest relative difference {worst.max_rel:.3e} on {worst.name} (absolute "
                    f"{worst.max_abs:.3e} at t = {worst.t_at_max:.6g} s, of a peak {worst.scale:.3e})")
        out.append(f"{c.engine} [{c.version}] vs {c.reference} ({tag}): {said}")
        out += [f"    note: {n}" for n in c.notes]
    return "\n".join(out)


def write_csv(comparisons: list[Comparison], path: Path) -> None:
    with atomic_open(Path(path)) as fh:
        w = csv.writer(fh)
        w.writerow(["engine", "version", "reference", "same_algorithm", "variable", "max_abs", "max_rel",
                    "scale", "t_at_max", "samples", "skipped", "input_shifted"])
        for c in comparisons:
            for r in c.rows:
                w.writerow([c.engine, c.version, c.reference, c.same_algorithm, r.name, repr(r.max_abs),
                            repr(r.max_rel), repr(r.scale), repr(r.t_at_max), r.samples, r.skipped, r.shifted])


def overlay_plot(ref_time: np.ndarray, ref_values: dict[str, np.ndarray], reference: str,
                 engines: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]], variables: list[str],
                 path: Path, units: dict[str, str] | None = None, max_panels: int = 6, title: str = "") -> Path:
    """Trajectories of `variables` (at most max_panels, the first ones: the caller ranks them by difference)
    from our master and every engine, overlaid, each above a panel of the differences engine - `reference`
    on the same grid (the engines' values are aligned to it; NaN gaps left out), in the variables' SI units."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = variables[:max_panels]
    cols = 3 if len(names) > 4 else max(1, len(names))
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(2 * rows, cols, figsize=(5 * cols, 1.0 + 4.2 * rows), squeeze=False, sharex=True,
                             gridspec_kw={"height_ratios": [2, 1] * rows}, layout="constrained")
    styles = ["--", ":", "-."]
    for k, name in enumerate(names):
        ax, diff = axes[2 * (k // cols), k % cols], axes[2 * (k // cols) + 1, k % cols]
        ours = _as_float(ref_values[name])
        ax.plot(ref_time, ours, "-", lw=2.0, color="0.6", label=reference)
        for (label, (t, vals)), ls in zip(engines.items(), styles * 4):
            if name in vals:
                ax.plot(t[:len(vals[name])], vals[name], ls, lw=1.2, label=label)
                n = min(len(vals[name]), len(ours))
                diff.plot(t[:n], _as_float(vals[name])[:n] - ours[:n], ls, lw=1.0, label=label)
        unit = (units or {}).get(name, "") or "1"
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(f"[{unit}]", fontsize=8)
        diff.set_ylabel(f"difference [{unit}]", fontsize=8)
        diff.axhline(0.0, color="0.6", lw=0.8)
        for a in (ax, diff):
            a.grid(True, alpha=0.3)
    for k in range(len(names), rows * cols):
        axes[2 * (k // cols), k % cols].set_visible(False)
        axes[2 * (k // cols) + 1, k % cols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("\n".join(textwrap.wrap(title, 110)) if title else
                 f"{', '.join(engines) or 'no engine'} against {reference}; below each: engine - {reference}",
                 fontsize=10)
    path = Path(path)
    write_png(fig, path)
    return path
