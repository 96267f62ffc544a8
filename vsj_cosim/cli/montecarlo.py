"""`vsj-cosim run SCENARIO --monte-carlo N --seed S`: sample the scenario's [uncertainty] section, run every
sample through the sweep machinery (local worker processes or a Dask scheduler; each sample's files in its
own sub-folder, as a sweep combination's), and write into the output folder

- montecarlo.json: {"samples": N, "seed": S, "metrics": {"<metric>.<quantity>": {"mean", "std", "p05", "p50",
  "p95", "ci95": [lo, hi], "n", "unit"}}, the distributions as resolved, the failed samples with their reasons};
- samples.csv: one row per sample: its number, status, the sampled values, then every metric quantity;
- hist_<metric>.png: one histogram figure per metric (unless --no-plot);
- report.html: the set on one offline page (unless --no-plot): the uncertainty set, the statistics judged
  against the stated bounds, zoomable histograms, a sortable table of the samples linking their folders
  (output.report_pages);
- scenario.resolved.toml: the scenario with its [uncertainty] resolved to absolute spreads.

A sample that fails (its run stops with an error, or a drawn value lies outside its variable's range) is
recorded as failed with its reason; the statistics are those of the others. The statistics and the sampling
are in vsj_cosim.study.montecarlo.
"""
from __future__ import annotations

import csv
import functools
import io
import json
import shutil
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..master.run import Result, compiled_loop_available
from ..output import report
from ..output.atomic import write_text
from ..output.progress import Progress
from ..output.resultset import ResultSet, safe_name, unique_names
from ..output.results import _clean, write_resolved
from ..result import MetricResult
from ..units import format_value as fmt
from ..study.montecarlo import METHOD, Sample, draw_samples, statistics
from ..study.sweep_dask import run_sweep_anywhere
from ..system.scenario import Scenario
from ..api.result_set import INTERRUPTED_SUFFIX, folder_observer
from ..output.run_folder import OutputOptions
from .runner import ENGINE_TEXT, RunSettings, folder_placer, say, unique_folders

MC_FILES = ("montecarlo.json", "samples.csv", "scenario.resolved.toml")


def finish_sample(stage: Path, folders: dict[int, str], formats: tuple[str, ...], extra: dict | None, index: int,
                  label: str, combo: Scenario, result: Result | None, error: str) -> list[MetricResult] | None:
    """A worker's last step for one sample: its sub-folder's files (results, metrics.json, the sample's
    resolved scenario; no figures); returns its metrics, or None when nothing was recorded."""
    if result is None:
        return None
    folder = folder_observer(folder_placer(stage / folders[index]), combo, OutputOptions(formats, plots=False),
                             label, extra)
    return folder.write(result).metrics


def execute_monte_carlo(sc: Scenario, out: Path, n: int, seed: int, settings: RunSettings = RunSettings()) -> int:
    """Run n samples of the scenario's [uncertainty] and write the result set under `out`; the exit status."""
    rs = ResultSet(out)
    try:
        return _execute(sc, rs, n, seed, settings)
    finally:
        rs.discard()


class SampleStatus(NamedTuple):
    """How one sample ended: its metrics (None if it failed), its error ("" if none) and its folder (None if
    it has none)."""
    metrics: list[MetricResult] | None
    error: str
    folder: str | None


def _execute(sc: Scenario, rs: ResultSet, n: int, seed: int, settings: RunSettings) -> int:
    make_plots, quiet, engine = settings.outputs.plots, settings.outputs.quiet, settings.engine
    formats, extra, out_note = settings.outputs.formats, settings.extra, settings.out_note
    scheduler, ship_fmus, jobs = settings.scheduler, settings.ship_fmus, settings.jobs
    samples = draw_samples(sc, n, seed)
    tell = (lambda _msg="": None) if quiet else say
    for line in report.header(sc, 1, list(settings.overrides)) + sc.experiment.origin_lines():
        tell(line)
    tell(f"  monte carlo: {n} samples, seed {seed}, of {len(sc.study.uncertainty)} uncertain value(s):")
    for key, spec in sc.study.uncertainty.items():
        params = ", ".join(f"{k} = {v}" for k, v in spec.parameters().items() if k not in ("dist", "note"))
        tell(f"    {key}: {spec.dist} ({params}; nominal {spec.nominal_text})")
    if out_note:
        tell(f"  output: {out_note}")
    if engine == "c" and not compiled_loop_available(lambda msg: say(f"  {msg}")):
        engine = "python"
    tell(f"  engine: {ENGINE_TEXT[engine]}")
    where = f"Dask scheduler {scheduler}" + (" (FMUs shipped)" if ship_fmus else "") if scheduler else \
        f"local worker processes ({jobs or 'one per core'})"
    tell(f"  samples run on: {where}")

    runnable = [s for s in samples if s.scenario is not None]
    hist_names = _histogram_names(sc) if make_plots else []
    names = unique_folders([s.label for s in samples], [*MC_FILES, "report.html", *hist_names])
    folders = {i: names[s.index] for i, s in enumerate(runnable)}
    for folder in folders.values():
        rs.path(f"{folder}/metrics.json")  # reserve each sub-folder in the set
    from ..study.sweep import SweepInterrupted  # noqa: PLC0415

    interrupted = False
    outcomes: list = []
    if runnable:
        combos = [(s.label, s.scenario) for s in runnable]
        finish = functools.partial(finish_sample, rs.stage, folders, formats, extra)
        try:
            with Progress(f"monte carlo {sc.name}", total=len(combos), unit="run", quiet=quiet, delay=0.0) as bar:
                outcomes = run_sweep_anywhere(combos, scheduler=scheduler, jobs=jobs, engine=engine,
                                              ship_fmus=ship_fmus, finish=finish,
                                              progress=lambda done, total, label: bar.advance(detail=label))
        except SweepInterrupted as stop:
            interrupted, outcomes = True, stop.partial
            for i, entry in enumerate(outcomes):
                if entry is None:
                    shutil.rmtree(rs.stage / folders[i], ignore_errors=True)
    status: dict[int, SampleStatus] = {}  # by sample index
    for s in samples:
        if s.scenario is None:
            status[s.index] = SampleStatus(None, s.error, None)
    for i, (s, entry) in enumerate(zip(runnable, outcomes)):
        if entry is None:
            status[s.index] = SampleStatus(None, "not run (interrupted)", None)
            continue
        metrics, error = entry.result, entry.error
        status[s.index] = SampleStatus(metrics if not error else None, error,
                                       folders[i] if metrics is not None else None)

    columns, units = _metric_columns([status[s.index].metrics for s in samples])
    table = {col: [_value(status[s.index].metrics, col) for s in samples] for col in columns}
    stats = {f"{name}.{q}": {**statistics([v for v in table[(name, q)] if v is not None], seed),
                             "unit": units[(name, q)]} for name, q in columns}
    failed = [{"sample": s.index + 1, "label": s.label, "error": status[s.index].error} for s in samples
              if status[s.index].error]
    data = {"scenario": sc.name, "source": str(sc.path), "samples": n, "seed": seed,
            "status": "interrupted" if interrupted else "complete",
            "completed": n - len(failed), "failed": failed,
            "parameters": {k: {**u.parameters(), "nominal": u.nominal_text if u.labels else u.nominal,
                               "drawn": _drawn(u, [s.values[k] for s in samples])}
                           for k, u in sc.study.uncertainty.items()},
            "metrics": stats, "method": METHOD, "notes": sc.study.notes, **(extra or {}),
            "folders": {s.label: status[s.index].folder for s in samples}}
    write_text(rs.path("montecarlo.json"), json.dumps(_clean(data), indent=2) + "\n")
    write_text(rs.path("samples.csv"), samples_csv(sc, samples, status, columns, units, table))
    write_resolved(rs.path("scenario.resolved.toml"), sc)
    files = list(MC_FILES)
    if interrupted:  # as runner._sweep: the samples that finished never replace a complete set; no histograms
        rs.divert(INTERRUPTED_SUFFIX)
        make_plots = False
    if make_plots and any(st["n"] for st in stats.values()):
        files += _write_histograms(rs, sc, n, seed, columns, units, table, stats, hist_names)
    if make_plots:  # the page is a figure of the set too: --no-plot leaves it out, as a run's
        from ..output.report_pages import montecarlo_page  # noqa: PLC0415

        rows = _sample_rows(sc, samples, status)
        write_text(rs.path("report.html"),
                   montecarlo_page(sc, data, columns, units, table, rows, list(settings.overrides)))
        files.append("report.html")
    rs.commit()
    for line in stats_table(stats):
        say(line)
    state = "interrupted" if interrupted else "complete"
    if failed:
        state += f"; {len(failed)} of {n} samples failed, the statistics are those of the others"
    say(f"wrote {rs.shown}/ ({state}): {', '.join(files)} and one sub-folder per sample run")
    for entry in failed:
        print(f"vsj-cosim: error: {entry['label']}: {entry['error']}", file=sys.stderr)
    if interrupted:
        print(f"vsj-cosim: interrupted: {rs.requested} was left as it was", file=sys.stderr)
        return 130
    return 1 if failed else 0


def _sample_rows(sc: Scenario, samples: list[Sample], status: dict):
    """The samples as the page shows them: what samples.csv says of each, and its folder where it was kept."""
    from ..output.report_pages import SampleRows  # noqa: PLC0415

    out = SampleRows([], [], [], [], [], [])
    for s in samples:
        metrics, error, folder = status[s.index]
        out.labels.append(s.label)
        out.status.append(_status(error))
        out.sampled.append([_shown(sc.study.uncertainty[key], s.values[key]) for key in sc.study.uncertainty])
        out.metrics.append(metrics)
        out.errors.append(error)
        out.folders.append(folder)
    return out


def _status(error: str) -> str:
    return ("not run" if error.startswith("not run (") else "failed") if error else "complete"


def _shown(spec, value):
    """A sampled value as samples.csv writes it: an Enumeration's item by its name."""
    return dict(zip(spec.values, spec.labels)).get(value, value) if spec.labels else value


def _drawn(spec, values: list) -> dict:
    """What the samples hold beside what was asked: mean and std (ddof 1) against the distribution's, or
    for a choice how often each value was drawn."""
    if spec.dist == "choice":
        labels = dict(zip(spec.values, spec.labels or [str(v) for v in spec.values]))
        return {"counts": {labels[v]: values.count(v) for v in spec.values}}
    x = np.asarray(values, dtype=float)
    return {"mean": float(np.mean(x)), "std": float(np.std(x, ddof=1)) if len(x) > 1 else None,
            "expected_mean": spec.expected_mean(), "expected_std": spec.expected_std()}


def _metric_columns(per_sample: list[list[MetricResult] | None]) -> tuple[list[tuple[str, str]], dict]:
    """(metric name, quantity) in the order of the first sample that has them, and their units."""
    columns: list[tuple[str, str]] = []
    units: dict[tuple[str, str], str] = {}
    for metrics in per_sample:
        for m in metrics or []:
            for q in m.values:
                if (m.name, q) not in units:
                    columns.append((m.name, q))
                    units[(m.name, q)] = m.units.get(q, "")
    return columns, units


def _value(metrics: list[MetricResult] | None, col: tuple[str, str]) -> float | None:
    for m in metrics or []:
        if m.name == col[0] and col[1] in m.values:
            return float(m.values[col[1]])
    return None


def _text(value) -> str:
    if isinstance(value, bool):
        return str(int(value))
    return repr(value) if isinstance(value, float) else str(value)


def samples_csv(sc: Scenario, samples: list[Sample], status: dict, columns: list[tuple[str, str]], units: dict,
                table: dict) -> str:
    """One row per sample: sample (1-based), status, every sampled value (Enumeration items by name; floats as
    repr, which reads back to the same double), every metric quantity (empty when not computed), error."""
    keys = list(sc.study.uncertainty)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["sample", "status"]
    for key in keys:
        inst, var = key.split(".", 1)
        unit = sc.system.variables[inst][var].unit
        head.append(f"{key} [{unit}]" if unit else key)
    head += [f"{name}.{q} [{units[(name, q)]}]" if units[(name, q)] else f"{name}.{q}" for name, q in columns]
    w.writerow(head + ["error"])
    for s in samples:
        _metrics, error, _folder = status[s.index]
        row = [s.index + 1, _status(error)]
        row += [_text(_shown(sc.study.uncertainty[key], s.values[key])) for key in keys]
        row += ["" if table[c][s.index] is None else repr(table[c][s.index]) for c in columns]
        w.writerow(row + [error])
    return buf.getvalue()


def stats_table(stats: dict[str, dict]) -> list[str]:
    rows = [("metric", "mean", "std", "p05", "p50", "p95", "ci95 of the mean", "n")]
    for label, st in stats.items():
        unit = st["unit"]
        if st["mean"] is None:
            rows.append((label, "n/a", "", "", "", "", "", "0"))
            continue
        rows.append((label, *(fmt(st[k], unit) for k in ("mean", "std", "p05", "p50", "p95")),
                     f"[{fmt(st['ci95'][0], unit)}, {fmt(st['ci95'][1], unit)}]", str(st["n"])))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  " + "  ".join(c.ljust(widths[i]) for i, c in enumerate(r)).rstrip() for r in rows]
    lines.insert(1, "  " + "-" * (sum(widths) + 2 * len(widths)))
    return ["metrics over the samples:"] + lines


def _histogram_names(sc: Scenario) -> list[str]:
    names = list(dict.fromkeys(m.name for m in sc.study.metrics))
    return unique_names([f"hist_{safe_name(name.lower(), 'metric')}.png" for name in names], set(MC_FILES))


def _write_histograms(rs: ResultSet, sc: Scenario, n: int, seed: int, columns, units, table, stats,
                      file_names: list[str]) -> list[str]:
    from ..output.histograms import plot_metric_histograms  # noqa: PLC0415 - matplotlib only when plotting

    written = []
    metric_names = list(dict.fromkeys(m.name for m in sc.study.metrics))
    for name, file_name in zip(metric_names, file_names):
        quantities = [(q, [v for v in table[(m, q)] if v is not None and v == v], units[(m, q)], stats[f"{m}.{q}"])
                      for m, q in columns if m == name]
        quantities = [item for item in quantities if item[1]]
        if not quantities:
            continue
        done = sum(1 for v in table[columns[0]] if v is not None)
        plot_metric_histograms(f"{sc.name}: {name} over {done} of {n} Monte Carlo samples (seed {seed})",
                               quantities, rs.path(file_name))
        written.append(file_name)
    return written
