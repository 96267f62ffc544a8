"""`vsj-cosim run`: run a scenario (or its sweep) and write every output into one folder."""
from __future__ import annotations

import io
import json
import sys
from pathlib import Path
from typing import Callable

from ..output import plots, report
from ..output.atomic import write_text
from ..errors import SimulationError
from ..master.run import Result, compiled_loop_available, run_scenario
from ..study.metrics import MetricResult, evaluate_all
from ..output.progress import Progress
from ..output.resultset import ResultSet, safe_name, unique_names
from ..output.results import _clean, run_info, write_csv, write_metrics, write_resolved
from ..system.scenario import PlotSpec, Scenario
from ..study.sweep_dask import run_sweep_anywhere


def say(msg: str = "") -> None:
    print(msg, flush=True)


Place = Callable[[str], Path]


def write_run(place: Place, sc: Scenario, result: Result, metrics: list[MetricResult], make_plots: bool,
              combination: str = "", extra: dict | None = None) -> list[str]:
    """All outputs of one run, each at place(name) (a checked path inside the result set); returns the names."""
    write_csv(place("results.csv"), result)
    write_metrics(place("metrics.json"), sc, result, metrics, extra)
    write_resolved(place("scenario.resolved.toml"), sc)
    names = ["results.csv", "metrics.json", "scenario.resolved.toml"]
    if make_plots and len(result.time):
        names += write_plots(place, sc.plots, names,
                             lambda spec, path: plots.plot_run(spec, result, sc.name, path, combination))
    return names


def write_plots(place: Place, specs: list[PlotSpec], taken: list[str],
                draw: Callable[[PlotSpec, Path], None]) -> list[str]:
    """draw(spec, path) for every plot of the scenario, each under its own file name; returns the names."""
    names = plots.file_names(specs, {n.lower() for n in taken})
    for spec, name in zip(specs, names):
        draw(spec, place(name))
    return names


def metrics_of(sc: Scenario, result: Result) -> list[MetricResult]:
    """The scenario's metrics; none for a run that failed before its first step (one row)."""
    return evaluate_all(sc.metrics, result) if len(result.time) > 1 else []


SWEEP_FILES = ("summary.json", "summary.txt", "scenario.resolved.toml")


def unique_folders(labels: list[str], plot_names: list[str] = ()) -> list[str]:
    """Sub-folder names from labels (one safe path component each: a label `..` or `a/b` names no other
    folder); a clash with another label or with a file of the sweep's own gets a numeric suffix."""
    return unique_names([safe_name(label) for label in labels],
                        {n.lower() for n in (*SWEEP_FILES, *plot_names)})


def placer(rs: ResultSet, sub: str = "") -> Place:
    return lambda name: rs.path(f"{sub}/{name}" if sub else name)


ENGINE_TEXT = {"c": "c (compiled stepping loop, vsj_cosim.master.fastloop)", "python": "python (pure-Python stepping loop)"}


def execute(sc: Scenario, out: Path, make_plots: bool = True, jobs: int | None = None, engine: str = "c",
            scheduler: str | None = None, ship_fmus: bool = False, quiet: bool = False,
            overrides: list[str] | None = None, out_note: str = "") -> int:
    """Run the scenario (a sweep: every combination, on this machine's cores or on the Dask scheduler
    at `scheduler`) and write every output under `out` as one result set; returns the exit status.
    `overrides` are printed in the header and stored in metrics.json ("overrides")."""
    rs = ResultSet(out)  # --out is checked before anything runs (exit status 2)
    try:
        return _execute(sc, rs, make_plots, jobs, engine, scheduler, ship_fmus, quiet, list(overrides or []),
                        out_note)
    finally:
        rs.discard()  # a failure or Ctrl-C leaves the output folder as it was


def _execute(sc: Scenario, rs: ResultSet, make_plots: bool, jobs: int | None, engine: str, scheduler: str | None,
             ship_fmus: bool, quiet: bool, overrides: list[str], out_note: str) -> int:
    combos = sc.combinations()
    tell = (lambda _msg="": None) if quiet else say
    for line in report.header(sc, len(combos), overrides):
        tell(line)
    if out_note:
        tell(f"  output: {out_note}")
    if engine == "c" and not compiled_loop_available(lambda msg: say(f"  {msg}")):
        engine = "python"  # said why; the workers of a sweep would fall back silently
    tell(f"  engine: {ENGINE_TEXT[engine]}")
    extra = {"overrides": overrides} if overrides else None
    if len(combos) == 1:
        if scheduler:
            tell("  note: --scheduler applies to sweeps; this single run runs here")
        return _single(sc, rs, make_plots, engine, extra, quiet)
    where = f"Dask scheduler {scheduler}" + (" (FMUs shipped)" if ship_fmus else "") if scheduler else \
        f"local worker processes ({jobs or 'one per core'})"
    tell(f"  sweep runs on: {where}")
    return _sweep(sc, combos, rs, make_plots, jobs, engine, scheduler, ship_fmus, extra, quiet)


def _progress_stream(quiet: bool):
    """--quiet: the progress bar draws into nothing."""
    return io.StringIO() if quiet else None


def _single(sc: Scenario, rs: ResultSet, make_plots: bool, engine: str, extra: dict | None, quiet: bool) -> int:
    bar = Progress(f"running {sc.name}", stream=_progress_stream(quiet))
    try:
        result = run_scenario(sc, progress=bar, engine=engine)
        error = ""
    except SimulationError as exc:
        result, error = exc.partial, str(exc)
    finally:
        bar.done()
    if result is None:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print(f"  nothing was recorded (the failure happened before the first sample); {rs.shown} is unchanged",
              file=sys.stderr)
        return 1
    metrics = metrics_of(sc, result)
    names = write_run(placer(rs), sc, result, metrics, make_plots, extra=extra)
    rs.commit()
    shown = rs.shown
    say(f"  run: {result.steps} steps in {result.wall_time:.2f} s wall time ({result.engine} loop)"
        + (f", {result.warnings} FMU warning(s)" if result.warnings else ""))
    if metrics:
        say("metrics (paper values beside ours):")
        for line in report.metrics_table(metrics):
            say(line)
    say(f"wrote {shown}/ (complete): {', '.join(names)}")
    if error:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print(f"  the {len(result.time)} rows recorded up to the failure are in {shown / 'results.csv'} "
              "(metrics.json says status \"failed\")", file=sys.stderr)
        return 1
    return 0


def _sweep(sc: Scenario, combos, rs: ResultSet, make_plots: bool, jobs: int | None, engine: str,
           scheduler: str | None, ship_fmus: bool, extra: dict | None, quiet: bool) -> int:
    bar = Progress(f"sweep {sc.name}", stream=_progress_stream(quiet), delay=0.0)
    results = run_sweep_anywhere(combos, scheduler=scheduler, jobs=jobs, engine=engine, ship_fmus=ship_fmus,
                                 progress=lambda done, n, label: bar(done / n, f"{done}/{n} ({label})"))
    bar.done()
    rows, runs, failed = [], [], 0
    plot_names = plots.file_names(sc.plots) if make_plots else []
    folders = unique_folders([label for label, _sc in combos], plot_names)
    for (label, combo), (_l, result, error), folder in zip(combos, results, folders):
        if result is None:
            rows.append((label, [], error))
            failed += 1
            continue
        metrics = metrics_of(combo, result)
        write_run(placer(rs, folder), combo, result, metrics, make_plots, combination=label, extra=extra)
        rows.append((label, metrics, error))
        runs.append((label, result))
        failed += bool(error)
    summary = {"scenario": sc.name, "paper": sc.paper, "notes": sc.notes, "algorithm": sc.algorithm,
               **(extra or {}),
               "combinations": [{"label": label, "folder": folder, "error": err,
                                 "metrics": [m.as_dict() for m in metrics]}
                                for (label, metrics, err), folder in zip(rows, folders)]}
    if runs:
        summary.update({k: v for k, v in run_info(sc, runs[0][1]).items() if k in ("order", "order_reason")})
    write_text(rs.path("summary.json"), json.dumps(_clean(summary), indent=2) + "\n")
    write_text(rs.path("summary.txt"), "\n".join(report.sweep_table(rows)) + "\n")
    write_resolved(rs.path("scenario.resolved.toml"), sc)
    names = list(SWEEP_FILES)
    if make_plots and runs:
        drawn = [r for r in runs if len(r[1].time)]
        names += write_plots(placer(rs), sc.plots, names,
                             lambda spec, path: plots.plot_sweep(spec, drawn, sc.name, path))
    rs.commit()
    say("metrics per combination:")
    for line in report.sweep_table(rows):
        say(line)
    say(f"wrote {rs.shown}/ (complete): {', '.join(names)} and one sub-folder per combination")
    for label, _m, err in rows:
        if err:
            print(f"vsj-cosim: error: combination {label}: {err}", file=sys.stderr)
    return 1 if failed else 0
