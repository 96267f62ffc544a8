"""`vsj-cosim run`: run a scenario (or its sweep) and write every output into one folder, swapped in whole."""
from __future__ import annotations

import dataclasses
import errno
import functools
import json
import os
import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..output import report
from ..output.atomic import write_text
from ..errors import SimulationError
from ..master.run import (Interrupted, Result, check_engine, compiled_loop_available, model_exchange_instances,
                          run_scenario)
from ..master import isolated
from ..output.plot_specs import plotted, run_plots
from ..output.progress import Progress
from ..output.resultset import ResultSet, safe_name, unique_names
from ..output.results import _clean, run_info, write_metrics, write_resolved
from ..output.writers import FORMATS, write_results
from ..system.scenario import PlotSpec, Scenario
from ..study.sweep_dask import run_sweep_anywhere

if TYPE_CHECKING:
    from ..result import MetricResult


def say(msg: str = "") -> None:
    print(msg, flush=True)


Place = Callable[[str], Path]
RUN_FILES = ("metrics.json", "scenario.resolved.toml")  # beside the results files of every run


def write_run(place: Place, sc: Scenario, result: Result, make_plots: bool, formats: tuple[str, ...] = ("csv",),
              quiet: bool = True, csv_stream=None, combination: str = "", extra: dict | None = None,
              parallel_plots: bool = False, plot_rows=None) -> tuple[list[str], list[MetricResult]]:
    """All outputs of one run, each at place(name) (a checked path inside the result set); returns the names
    and the metrics. csv_stream: results.csv as written during the run (output.csv_writer.StreamingCsv),
    finished here. parallel_plots: a long run's figures are begun by a forked helper (output.plot_pool)
    while this process writes the other files. plot_rows: the rows the figures keep, found while stepping
    (output.decimate.StreamingEnvelope), if they were."""
    files = [FORMATS[f] for f in formats] + list(RUN_FILES)
    plotting = _plot_pool(place, sc, result, files, combination,
                          parallel_plots and len(result.time) >= PARALLEL_PLOT_ROWS, plot_rows) if make_plots else None
    try:
        metrics = metrics_of(sc, result, quiet)
        with Progress("writing results", total=len(result.time), unit="row", quiet=quiet) as bar:
            names = write_results(place, result, list(formats), sc.name, progress=bar, csv_stream=csv_stream)
        write_metrics(place("metrics.json"), sc, result, metrics, extra)
        write_resolved(place("scenario.resolved.toml"), sc)
        names += list(RUN_FILES)
        if plotting is not None:
            with Progress("plots", total=len(plotting.jobs), unit="plot", quiet=quiet) as bar:
                plotting.finish(bar.advance)
            names += [path.name for _spec, path in plotting.jobs]
        if make_plots:  # the page is a figure of the run too (--no-plot leaves it out); written once the PNGs
            # are, so that the plot helper forked above shares their drawing with this process as before
            from ..output.report_html import write_report  # noqa: PLC0415

            write_report(place("report.html"), sc, result, metrics, combination, (extra or {}).get("overrides"))
            names.append("report.html")
    finally:
        if plotting is not None:
            plotting.close()
    return names, metrics


# A long run's figures are drawn in two processes: matplotlib costs about 0.1 s a figure whatever the run's
# length, which made plotting the larger part of a 1M-step run's time after stepping. Below this many rows
# forking costs more than it saves.
PARALLEL_PLOT_ROWS = 200_000


def _plot_pool(place: Place, sc: Scenario, result: Result, taken: list[str], combination: str, parallel: bool,
               rows=None):
    """The run's figures as a PlotPool (none for a run without rows or plots), the helper forked already."""
    specs = run_plots(sc)
    if not len(result.time) or not specs:
        return None
    from ..output import plots  # noqa: PLC0415 - matplotlib only when plotting
    from ..output.decimate import for_plots  # noqa: PLC0415

    drawn: list[Result] = []  # decimated on first use: by the helper while this process writes the results

    def draw(spec: PlotSpec, path: Path) -> None:
        if not drawn:
            drawn.append(for_plots(result, _plotted(sc), keep=rows))
        plots.plot_run(spec, drawn[0], sc.name, path, combination)
    return _pool(place, specs, taken, draw, parallel)


def _pool(place: Place, specs: list[PlotSpec], taken: list[str], draw: Callable[[PlotSpec, Path], None],
          parallel: bool):
    from ..output import plots  # noqa: PLC0415
    from ..output.plot_pool import PlotPool  # noqa: PLC0415

    names = plots.file_names(specs, {n.lower() for n in taken})
    return PlotPool(draw, [(spec, place(name)) for spec, name in zip(specs, names)], parallel)  # paths checked here


def write_plots(place: Place, specs: list[PlotSpec], taken: list[str], draw: Callable[[PlotSpec, Path], None],
                quiet: bool = True, parallel: bool = False) -> list[str]:
    """draw(spec, path) for every plot, each under its own file name; returns the names. parallel: a forked
    helper draws some of them (output.plot_pool)."""
    with _pool(place, specs, taken, draw, parallel) as pool, \
            Progress("plots", total=len(specs), unit="plot", quiet=quiet) as bar:
        pool.finish(bar.advance)
        return [path.name for _spec, path in pool.jobs]


def metrics_of(sc: Scenario, result: Result, quiet: bool = True) -> list[MetricResult]:
    """The scenario's metrics; none for a run that failed before its first step (one row)."""
    from ..study.metrics import evaluate_all  # noqa: PLC0415 - imported when a run has finished

    if len(result.time) <= 1:
        return []
    with Progress("metrics", total=len(sc.metrics), unit="metric", quiet=quiet) as bar:
        out = []
        for spec in sc.metrics:
            out += evaluate_all([spec], result)
            bar.advance()
        return out


SWEEP_FILES = ("summary.json", "summary.txt", "scenario.resolved.toml")


def unique_folders(labels: list[str], plot_names: list[str] = ()) -> list[str]:
    """Sub-folder names from labels (one safe path component each: a label `..` or `a/b` names no other
    folder); a clash with another label or with a file of the sweep's own gets a numeric suffix."""
    return unique_names([safe_name(label) for label in labels],
                        {n.lower() for n in (*SWEEP_FILES, *plot_names)})


def placer(rs: ResultSet, sub: str = "") -> Place:
    return lambda name: rs.path(f"{sub}/{name}" if sub else name)


def folder_placer(folder: Path) -> Place:
    """Checked paths inside one combination's folder of a staged result set, for a sweep worker (which has
    no ResultSet of its own): the folder name is already safe, the file names are the writers' own."""
    root = folder.resolve()

    def place(name: str) -> Path:
        target = (root / name).resolve()
        if not target.is_relative_to(root) or target == root:
            raise ValueError(f"{name}: not a path inside {folder}")
        target.parent.mkdir(parents=True, exist_ok=True)
        return target
    return place


INTERRUPTED_SUFFIX = "-interrupted"
# A write the file system refused for want of room (tests/fuzz/disk_fuzz.py: a traceback before): exit status 1.
DISK_ERRORS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS})


ENGINE_TEXT = {"c": "c (compiled stepping loop, vsj_cosim.master.fastloop)", "python": "python (pure-Python stepping loop)"}


def execute(sc: Scenario, out: Path, make_plots: bool = True, jobs: int | None = None, engine: str = "c",
            scheduler: str | None = None, ship_fmus: bool = False, formats: tuple[str, ...] = ("csv",),
            quiet: bool = False, overrides: list[str] | None = None, out_note: str = "", isolate: bool | None = None) -> int:
    """Run the scenario (a sweep: every combination, on this machine's cores or on the Dask scheduler
    at `scheduler`) and write every output under `out` as one result set; returns the exit status.
    formats: the results files (vsj_cosim.output.writers); quiet: no header, notes or progress bars;
    `overrides` are printed in the header and stored in metrics.json ("overrides"). isolate: a single run in a
    child process (vsj_cosim.master.isolated; None: when a third-party FMU is in it)."""
    rs = ResultSet(out)  # --out is checked before anything runs (exit status 2)
    try:
        return _execute(sc, rs, make_plots, jobs, engine, scheduler, ship_fmus, formats, quiet,
                        list(overrides or []), out_note, isolate)
    except OSError as exc:
        if exc.errno not in DISK_ERRORS:
            raise
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"vsj-cosim: error: writing the results failed: {exc.strerror}{where}; {rs.shown} was left as it "
              "was", file=sys.stderr)
        return 1
    finally:
        rs.discard()  # a failure or Ctrl-C leaves the output folder as it was


def _execute(sc: Scenario, rs: ResultSet, make_plots: bool, jobs: int | None, engine: str, scheduler: str | None,
             ship_fmus: bool, formats: tuple[str, ...], quiet: bool, overrides: list[str], out_note: str,
             isolate: bool | None = None) -> int:
    check_engine(sc, engine)  # before the header: a scenario the engine cannot run is the file's error (exit 2)
    combos = sc.combinations()
    tell = (lambda _msg="": None) if quiet else say
    for line in report.header(sc, len(combos), overrides) + sc.origin_lines():
        tell(line)
    if out_note:
        tell(f"  output: {out_note}")
    if engine == "c" and not compiled_loop_available(lambda msg: say(f"  {msg}")):
        engine = "python"  # said why; the workers of a sweep would fall back silently
    me = model_exchange_instances(sc)
    if engine == "c" and me:  # the run would say so itself; here it is said once, in the header
        engine = "python"
        tell(f"  engine: {ENGINE_TEXT[engine]}: the compiled loop cannot call the Model Exchange integrator of "
             f"{', '.join(me)}")
    else:
        tell(f"  engine: {ENGINE_TEXT[engine]}")
    for name in me:
        spec = sc.instances[name]
        tell(f"  {name}: Model Exchange, {spec.solver.describe(sc.tolerance_of(name), sc.start_time, sc.stop_time)}")
    extra = {"overrides": overrides} if overrides else None
    if len(combos) == 1:
        if scheduler:
            tell("  note: --scheduler applies to sweeps; this single run runs here")
        if isolated.wanted(sc, isolate):  # a crash inside a third-party FMU is reported, its rows kept
            outcome = isolated.run_isolated(sc, lambda: _single(sc, rs, make_plots, engine, formats, extra, quiet))
            return outcome if isinstance(outcome, int) else _crashed(sc, rs, outcome, formats, extra)
        return _single(sc, rs, make_plots, engine, formats, extra, quiet)
    where = f"Dask scheduler {scheduler}" + (" (FMUs shipped)" if ship_fmus else "") if scheduler else \
        f"local worker processes ({jobs or 'one per core'})"
    if not sc.reuse_instances:
        where += "; every FMU instantiated afresh per combination"
    tell(f"  sweep runs on: {where}")
    from ..master.loops import algebraic_loops  # noqa: PLC0415 - the workers' runs say nothing: said once here

    for loop in algebraic_loops(sc):
        print(loop.warning(), file=sys.stderr)
    return _sweep(sc, combos, rs, make_plots, jobs, engine, scheduler, ship_fmus, formats, extra, quiet)


def _csv_stream(path: Path, sc: Scenario):
    """results.csv written from the compiled loop's record while it steps (on the second core)."""
    from ..output.csv_writer import StreamingCsv  # noqa: PLC0415

    return StreamingCsv(path, list(sc.record), {r: sc.unit(r) for r in sc.record}, sc.start_time, sc.step)


def _import_in_background(module: str, then: str = ""):
    """Import `module` (matplotlib: about half a second) and call its function `then` (a warm-up) on a
    helper thread while the compiled loop, which releases the GIL, steps; returns the thread, to be
    joined after the run."""
    import importlib  # noqa: PLC0415
    import threading  # noqa: PLC0415

    def target() -> None:
        try:
            loaded = importlib.import_module(module)
            if then:
                getattr(loaded, then)()
        except Exception:  # noqa: BLE001 - the plotting code imports it again and reports the error there
            pass

    thread = threading.Thread(target=target, name="vsj-cosim-import", daemon=True)
    thread.start()
    return thread


def _plotted(sc: Scenario) -> list[str]:
    return plotted(sc)  # the figures' series, the tracking metrics' references, the saturation flags


def _envelope(sc: Scenario):
    """The plots' decimation (output.decimate) done while the compiled loop steps; None where the loop's
    record is not the result row for row (record_interval) or a plotted series is not in it."""
    from ..master.plan import numeric_record  # noqa: PLC0415
    from ..output.decimate import StreamingEnvelope, series_of  # noqa: PLC0415

    columns = {ref: j for j, ref in enumerate(numeric_record(sc))}
    refs = series_of(_plotted(sc), sc.record)
    if sc.record_every != 1 or not refs or not all(r in columns for r in refs):
        return None
    return StreamingEnvelope([columns[r] for r in refs], sc.n_steps + 1)


def _feeds(*consumers):
    """One stream callback for the compiled loop's watcher thread, feeding every consumer given."""
    active = [c.feed for c in consumers if c is not None]
    if not active:
        return None

    def feed(record, n_complete: int) -> None:
        for f in active:
            f(record, n_complete)
    return feed


def _single(sc: Scenario, rs: ResultSet, make_plots: bool, engine: str, formats: tuple[str, ...],
            extra: dict | None, quiet: bool) -> int:
    bar = Progress(f"stepping {sc.name}", total=sc.n_steps, unit="step", quiet=quiet)
    # Streaming needs every recorded column in the compiled loop's record: String columns are not there.
    streamable = "csv" in formats and engine == "c" and not any(
        sc.variables[ref.split(".", 1)[0]][ref.split(".", 1)[1]].type == "String" for ref in sc.record)
    stream = _csv_stream(rs.path("results.csv"), sc) if streamable else None
    envelope = _envelope(sc) if make_plots and run_plots(sc) and engine == "c" else None
    prefetch = _import_in_background("vsj_cosim.output.plots", "warm_up") if envelope is not None else None
    interrupted = False
    failure: SimulationError | None = None
    try:
        result = run_scenario(sc, progress=bar, engine=engine, stream=_feeds(stream, envelope),
                              observers=isolated.child_observers())
        error = ""
    except SimulationError as exc:
        result, error, failure = exc.partial, str(exc), exc
        interrupted = isinstance(exc, Interrupted)  # Ctrl-C while stepping: the rows so far are kept
    except BaseException:
        if stream is not None:
            stream.abort()
        raise
    finally:
        bar.done()
        if prefetch is not None:
            prefetch.join()
    if result is None and stream is not None:
        stream.abort()
    if result is None and failure is not None and not interrupted:
        # before the first sample: the FMU refused the parameters (a cross-parameter check), as validate says it
        from .commands.validate import initialization_refusal  # noqa: PLC0415
        print(f"vsj-cosim: error: {initialization_refusal(sc, failure)}", file=sys.stderr)
        print(f"  nothing was recorded; {rs.shown} is unchanged", file=sys.stderr)
        return 2
    if result is None:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print(f"  nothing was recorded (the failure happened before the first sample); {rs.shown} is unchanged",
              file=sys.stderr)
        return 1
    if interrupted:  # the rows so far never replace a complete set, and the user asked to stop: no plots
        rs.divert(INTERRUPTED_SUFFIX)
        make_plots = False
    keep = envelope.indices(result, _plotted(sc)) if envelope is not None and make_plots else None
    names, metrics = write_run(placer(rs), sc, result, make_plots, formats, quiet, csv_stream=stream, extra=extra,
                               parallel_plots=True, plot_rows=keep)
    rs.commit()
    shown = rs.shown
    if not quiet:  # -q: the metrics, the files written and the errors only
        say(f"  run: {result.steps} steps in {result.wall_time:.2f} s wall time ({result.engine} loop)"
            + (f", {result.warnings} FMU warning(s)" if result.warnings else ""))
    if metrics:
        say("metrics (paper values beside ours):")
        for line in report.metrics_table(metrics):
            say(line)
    if interrupted:
        say(f"wrote {shown}/ (interrupted: the rows until Ctrl-C, no plots): {', '.join(names)}")
        print(f"vsj-cosim: {error}: the {len(result.time)} rows recorded until then are in "
              f"{shown / 'results.csv'} (metrics.json says status \"interrupted\"); {rs.requested} was left as it was",
              file=sys.stderr)
        return 130
    say(f"wrote {shown}/ (complete): {', '.join(names)}")
    if error:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print(f"  the {len(result.time)} rows recorded up to the failure are in {shown / 'results.csv'} "
              "(metrics.json says status \"failed\")", file=sys.stderr)
        return 1
    return 0


def _crashed(sc: Scenario, rs: ResultSet, crash: isolated.Crash, formats: tuple[str, ...], extra: dict | None) -> int:
    """An isolated run's child died inside an FMU: the rows it had recorded, as a failed run's (exit status 1)."""
    print(f"vsj-cosim: error: {crash.message()}", file=sys.stderr)
    if not rs.stage.is_dir():  # the child had committed its set: the crash came after (e.g. in an FMU's free)
        print(f"  the run's results were written before the crash: {rs.shown}", file=sys.stderr)
        return 1
    if crash.partial is None:
        print(f"  no rows could be recovered; {rs.shown} is unchanged", file=sys.stderr)
        return 1
    for leftover in list(rs.stage.iterdir()):  # what the child had begun to write
        shutil.rmtree(leftover) if leftover.is_dir() and not leftover.is_symlink() else leftover.unlink()
    write_run(placer(rs), sc, crash.partial, False, formats, extra=extra)
    rs.commit()
    print(f"  the {len(crash.partial.time)} rows recorded before the crash are in {rs.shown / 'results.csv'} "
          "(metrics.json says status \"failed\"; no plots)", file=sys.stderr)
    return 1


def finish_combination(stage: Path, folders: list[str], make_plots: bool, formats: tuple[str, ...],
                       extra: dict | None, index: int, label: str, combo: Scenario, result: Result | None,
                       error: str):
    """A sweep worker's last step for one combination: its sub-folder's files written into the staged result
    set where it ran; returns (metrics, the result reduced to the plotted series) or None when nothing was
    recorded."""
    if result is None:
        return None
    _names, metrics = write_run(folder_placer(stage / folders[index]), combo, result, make_plots, formats,
                                combination=label, extra=extra)
    if not make_plots:  # the summary needs the run's order, not its samples
        return metrics, dataclasses.replace(result, time=result.time[:1].copy(), values={}, units={})
    from ..output.decimate import for_plots  # noqa: PLC0415

    return metrics, for_plots(result, _plotted(combo))


def _sweep(sc: Scenario, combos, rs: ResultSet, make_plots: bool, jobs: int | None, engine: str,
           scheduler: str | None, ship_fmus: bool, formats: tuple[str, ...], extra: dict | None, quiet: bool) -> int:
    plot_names: list[str] = []
    if make_plots:
        from ..output import plots  # noqa: PLC0415 - matplotlib only when plotting

        plot_names = plots.file_names(run_plots(sc))
    folders = unique_folders([label for label, _sc in combos], plot_names + (["report.html"] if make_plots else []))
    for folder in folders:
        rs.path(f"{folder}/metrics.json")  # reserve each sub-folder in the set (checked, no duplicates)
    from ..study.sweep import SweepInterrupted  # noqa: PLC0415

    interrupted = False
    try:
        with Progress(f"sweep {sc.name}", total=len(combos), unit="run", quiet=quiet, delay=0.0) as bar:
            results = run_sweep_anywhere(combos, scheduler=scheduler, jobs=jobs, engine=engine, ship_fmus=ship_fmus,
                                         progress=lambda done, n, label: bar.advance(detail=label),
                                         finish=functools.partial(finish_combination, rs.stage, folders, make_plots,
                                                                  formats, extra))
    except SweepInterrupted as stop:  # Ctrl-C: keep the combinations that finished, say which did not
        interrupted, results = True, stop.partial
        for i, entry in enumerate(results):
            if entry is None:
                shutil.rmtree(rs.stage / folders[i], ignore_errors=True)  # whatever a killed worker left
    for i, entry in enumerate(results):  # a combination that failed while writing, or whose worker died
        if entry is not None and entry[1] is None:  # mid-write, keeps no half-written folder
            shutil.rmtree(rs.stage / folders[i], ignore_errors=True)
    for part in rs.stage.rglob(".*.part"):  # a killed write's temporary file (atomic writes)
        part.unlink(missing_ok=True)
    ran = [entry is not None for entry in results]
    rows, runs, failed = [], [], 0
    for (label, _combo), entry in zip(combos, results):
        if entry is None:
            rows.append((label, [], "not run (the sweep was interrupted)"))
            continue
        _l, finished, error = entry
        if finished is None:
            rows.append((label, [], error))
            failed += 1
            continue
        metrics, result = finished
        rows.append((label, metrics, error))
        runs.append((label, result))
        failed += bool(error)
    summary = {"scenario": sc.name, "paper": sc.paper, "notes": sc.notes, "algorithm": sc.algorithm,
               "status": "interrupted" if interrupted else "complete",
               **(extra or {}),
               "combinations": [{"label": label, "folder": folder if did and (rs.stage / folder).is_dir() else None,
                                 "ran": did, "error": err,
                                 "metrics": [m.as_dict() for m in metrics]}
                                for (label, metrics, err), folder, did in zip(rows, folders, ran)]}
    if runs:
        summary.update({k: v for k, v in run_info(sc, runs[0][1]).items() if k in ("order", "order_reason")})
    write_text(rs.path("summary.json"), json.dumps(_clean(summary), indent=2) + "\n")
    write_text(rs.path("summary.txt"), "\n".join(report.sweep_table(rows)) + "\n")
    write_resolved(rs.path("scenario.resolved.toml"), sc)
    names = list(SWEEP_FILES)
    if interrupted:  # as a single run: what finished never replaces a complete sweep, and no overlay plots
        rs.divert(INTERRUPTED_SUFFIX)
        make_plots = False
    if make_plots:
        from ..output.report_html import sweep_page  # noqa: PLC0415

        write_text(rs.path("report.html"), sweep_page(sc, rows, [f if did else None for f, did in zip(folders, ran)],
                                                      [r for r in runs if len(r[1].time)], (extra or {}).get("overrides")))
        names.append("report.html")
    if make_plots and runs:
        drawn = [r for r in runs if len(r[1].time)]
        names += write_plots(placer(rs), run_plots(sc), names,
                             lambda spec, path: plots.plot_sweep(spec, drawn, sc.name, path), quiet)
    rs.commit()
    say("metrics per combination:")
    for line in report.sweep_table(rows):
        say(line)
    if interrupted:
        say(f"wrote {rs.shown}/: {', '.join(names)} and the sub-folders of the {sum(ran)} of {len(ran)} "
            "combinations that finished")
        print(f"vsj-cosim: interrupted: {sum(ran)} of {len(ran)} combinations ran; summary.json says which "
              f"(\"ran\": false for the others); {rs.requested} was left as it was", file=sys.stderr)
        return 130
    say(f"wrote {rs.shown}/ (complete): {', '.join(names)} and one sub-folder per combination")
    for label, _m, err in rows:
        if err:
            print(f"vsj-cosim: error: combination {label}: {err}", file=sys.stderr)
    return 1 if failed else 0
