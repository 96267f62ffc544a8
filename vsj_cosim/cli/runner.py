"""`vsj-cosim run`: run a scenario (or its sweep) and write every output into one folder, swapped in whole."""
from __future__ import annotations

import dataclasses
import errno
import functools
import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, NamedTuple

from ..output import report
from ..output.atomic import write_text
from ..api.result_set import INTERRUPTED_SUFFIX, FolderRun, folder_observer, placer, run_into_folder
from ..master import isolated
from ..master.run import check_engine, compiled_loop_available, model_exchange_instances
from ..output.plot_specs import plotted, run_plots
from ..output.progress import Progress, StepProgress
from ..output.resultset import ResultSet, safe_name, unique_names
from ..output.results import _clean, run_info, write_resolved
from ..output.run_folder import OutputOptions, Place, plot_pool
from ..system.scenario import PlotSpec, Scenario
from ..study.sweep_dask import run_sweep_anywhere

if TYPE_CHECKING:
    from ..master.run import Result
    from ..result import MetricResult


def say(msg: str = "") -> None:
    print(msg, flush=True)


@dataclass(frozen=True)
class RunSettings:
    """How `vsj-cosim run` runs a scenario and what it writes: the outputs of each run (formats, plots, quiet),
    the stepping loop, where a sweep's combinations run (jobs local processes, or the Dask scheduler at
    `scheduler`, the FMUs shipped to it), the overrides shown in the header and stored in metrics.json, and
    a note on the output folder for the header."""
    outputs: OutputOptions = OutputOptions()
    engine: str = "c"
    jobs: int | None = None
    scheduler: str | None = None
    ship_fmus: bool = False
    overrides: tuple[str, ...] = ()
    out_note: str = ""
    isolate: bool | None = None  # a single run in a child process (master/isolated.py; None: for foreign FMUs)

    @property
    def extra(self) -> dict | None:
        """The keys added to each metrics.json (and a sweep's summary.json)."""
        return {"overrides": list(self.overrides)} if self.overrides else None


def write_plots(place: Place, specs: list[PlotSpec], taken: list[str], draw: Callable[[PlotSpec, Path], None],
                quiet: bool = True, parallel: bool = False) -> list[str]:
    """draw(spec, path) for every plot, each under its own file name; returns the names. parallel: a forked
    helper draws some of them (output.plot_pool)."""
    with plot_pool(place, specs, taken, draw, parallel) as pool, \
            Progress("plots", total=len(specs), unit="plot", quiet=quiet) as bar:
        pool.finish(bar.advance)
        return [path.name for _spec, path in pool.jobs]


SWEEP_FILES = ("summary.json", "summary.txt", "scenario.resolved.toml")


def unique_folders(labels: list[str], plot_names: list[str] = ()) -> list[str]:
    """Sub-folder names from labels (one safe path component each: a label `..` or `a/b` names no other
    folder); a clash with another label or with a file of the sweep's own gets a numeric suffix."""
    return unique_names([safe_name(label) for label in labels],
                        {n.lower() for n in (*SWEEP_FILES, *plot_names)})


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


# A write the file system refused for want of room (tests/fuzz/disk_fuzz.py: a traceback before): exit status 1.
DISK_ERRORS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS})


ENGINE_TEXT = {"c": "c (compiled stepping loop, vsj_cosim.master.fastloop)", "python": "python (pure-Python stepping loop)"}


def execute(sc: Scenario, out: Path, settings: RunSettings = RunSettings()) -> int:
    """Run the scenario (a sweep: every combination, on this machine's cores or on the Dask scheduler
    settings.scheduler) and write every output under `out` as one result set; returns the exit status.
    settings.outputs.quiet: no header, notes or progress bars; settings.overrides are printed in the header
    and stored in metrics.json ("overrides"); settings.isolate: a single run in a child process
    (vsj_cosim.master.isolated; None: when a third-party FMU is in it)."""
    rs = ResultSet(out)  # --out is checked before anything runs (exit status 2)
    try:
        return _execute(sc, rs, settings)
    except OSError as exc:
        if exc.errno not in DISK_ERRORS:
            raise
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"vsj-cosim: error: writing the results failed: {exc.strerror}{where}; {rs.shown} was left as it "
              "was", file=sys.stderr)
        return 1
    finally:
        rs.discard()  # a failure or Ctrl-C leaves the output folder as it was


def _execute(sc: Scenario, rs: ResultSet, settings: RunSettings) -> int:
    engine, quiet = settings.engine, settings.outputs.quiet
    check_engine(sc, engine)  # before the header: a scenario the engine cannot run is the file's error (exit 2)
    combos = sc.combinations()
    tell = (lambda _msg="": None) if quiet else say
    for line in report.header(sc, len(combos), list(settings.overrides)) + sc.experiment.origin_lines():
        tell(line)
    if settings.out_note:
        tell(f"  output: {settings.out_note}")
    if engine == "c" and not compiled_loop_available(lambda msg: say(f"  {msg}")):
        engine = "python"  # said why; the workers of a sweep would fall back silently
    me = model_exchange_instances(sc)
    if engine == "c" and me:  # the run would say so itself; here it is said once, in the header
        engine = "python"
        tell(f"  engine: {ENGINE_TEXT[engine]}: the compiled loop cannot call the Model Exchange integrator of "
             f"{', '.join(me)}")
    else:
        tell(f"  engine: {ENGINE_TEXT[engine]}")
    exp = sc.experiment
    for name in me:
        spec = sc.system.instances[name]
        tell(f"  {name}: Model Exchange, {spec.solver.describe(exp.tolerance_of(name), exp.start_time, exp.stop_time)}")
    settings = dataclasses.replace(settings, engine=engine)
    if len(combos) == 1:
        if settings.scheduler:
            tell("  note: --scheduler applies to sweeps; this single run runs here")
        if isolated.wanted(sc, settings.isolate):  # a crash inside a third-party FMU is reported, its rows kept
            outcome = isolated.run_isolated(sc, lambda: _single(sc, rs, settings))
            return outcome if isinstance(outcome, int) else _crashed(sc, rs, outcome, settings)
        return _single(sc, rs, settings)
    where = f"Dask scheduler {settings.scheduler}" + (" (FMUs shipped)" if settings.ship_fmus else "") \
        if settings.scheduler else f"local worker processes ({settings.jobs or 'one per core'})"
    if not sc.options.reuse_instances:
        where += "; every FMU instantiated afresh per combination"
    tell(f"  sweep runs on: {where}")
    from ..master.loops import algebraic_loops  # noqa: PLC0415 - the workers' runs say nothing: said once here

    for loop in algebraic_loops(sc):
        print(loop.warning(), file=sys.stderr)
    return _sweep(sc, combos, rs, settings)


def _single(sc: Scenario, rs: ResultSet, settings: RunSettings) -> int:
    quiet = settings.outputs.quiet
    bar = Progress(f"stepping {sc.name}", total=sc.experiment.n_steps, unit="step", quiet=quiet)
    # a long run's figures are begun by a forked helper while this process writes the other files
    outputs = dataclasses.replace(settings.outputs, parallel_plots=True)
    try:
        run: FolderRun = run_into_folder(sc, rs, outputs, engine=settings.engine,
                                         observers=[StepProgress(bar), *isolated.child_observers()],
                                         extra=settings.extra)
    finally:
        bar.done()
    result, failure = run.result, run.failure
    error = str(failure) if failure is not None else ""
    if result is None and failure is not None and not run.interrupted:
        # before the first sample: the FMU refused the parameters (a cross-parameter check), as validate says it
        from .commands.validate import initialization_refusal  # noqa: PLC0415
        print(f"vsj-cosim: error: {initialization_refusal(sc, failure)}", file=sys.stderr)
        print(f"  nothing was recorded; {rs.shown} is unchanged", file=sys.stderr)
        return 2
    if result is None or run.files is None:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print(f"  nothing was recorded (the failure happened before the first sample); {rs.shown} is unchanged",
              file=sys.stderr)
        return 1
    names, metrics = run.files.names, run.files.metrics
    shown = rs.shown
    if not quiet:  # -q: the metrics, the files written and the errors only
        say(f"  run: {result.steps} steps in {result.wall_time:.2f} s wall time ({result.engine} loop)"
            + (f", {result.warnings} FMU warning(s)" if result.warnings else ""))
    if metrics:
        say("metrics (paper values beside ours):")
        for line in report.metrics_table(metrics):
            say(line)
    if run.interrupted:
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


def _crashed(sc: Scenario, rs: ResultSet, crash: isolated.Crash, settings: RunSettings) -> int:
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
    outputs = dataclasses.replace(settings.outputs, plots=False)
    folder_observer(placer(rs), sc, outputs, extra=settings.extra).write(crash.partial)
    rs.commit()
    print(f"  the {len(crash.partial.time)} rows recorded before the crash are in {rs.shown / 'results.csv'} "
          "(metrics.json says status \"failed\"; no plots)", file=sys.stderr)
    return 1


class Finished(NamedTuple):
    """What a sweep worker hands back for one combination: its metrics and its result reduced to what the
    summary needs (the plotted series, or only its first row without plots)."""
    metrics: list[MetricResult]
    result: Result


class SweepRow(NamedTuple):
    """One combination in summary.txt and the sweep's page: its label, metrics and error ("" if none)."""
    label: str
    metrics: list[MetricResult]
    error: str


class PlottedRun(NamedTuple):
    """One combination drawn in the sweep's overlay figures."""
    label: str
    result: Result


def finish_combination(stage: Path, folders: list[str], outputs: OutputOptions, extra: dict | None, index: int,
                       label: str, combo: Scenario, result: Result | None, error: str) -> Finished | None:
    """A sweep worker's last step for one combination: its sub-folder's files written into the staged result
    set where it ran; returns its metrics and the result reduced to the plotted series, or None when nothing
    was recorded."""
    if result is None:
        return None
    written = folder_observer(folder_placer(stage / folders[index]), combo, outputs, label, extra).write(result)
    if not outputs.plots:  # the summary needs the run's order, not its samples
        return Finished(written.metrics, dataclasses.replace(result, time=result.time[:1].copy(), values={},
                                                             units={}))
    from ..output.decimate import for_plots  # noqa: PLC0415

    return Finished(written.metrics, for_plots(result, plotted(combo)))


def _sweep(sc: Scenario, combos: list[tuple[str, Scenario]], rs: ResultSet, settings: RunSettings) -> int:
    make_plots, quiet, extra = settings.outputs.plots, settings.outputs.quiet, settings.extra
    # each combination's folder as a single run's, written by the worker that ran it (no progress bars there)
    outputs = OutputOptions(settings.outputs.formats, make_plots, quiet=True)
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
            results = run_sweep_anywhere(combos, scheduler=settings.scheduler, jobs=settings.jobs,
                                         engine=settings.engine, ship_fmus=settings.ship_fmus,
                                         progress=lambda done, n, label: bar.advance(detail=label),
                                         finish=functools.partial(finish_combination, rs.stage, folders, outputs,
                                                                  extra))
    except SweepInterrupted as stop:  # Ctrl-C: keep the combinations that finished, say which did not
        interrupted, results = True, stop.partial
        for i, entry in enumerate(results):
            if entry is None:
                shutil.rmtree(rs.stage / folders[i], ignore_errors=True)  # whatever a killed worker left
    for i, entry in enumerate(results):  # a combination that failed while writing, or whose worker died
        if entry is not None and entry.result is None:  # mid-write, keeps no half-written folder
            shutil.rmtree(rs.stage / folders[i], ignore_errors=True)
    for part in rs.stage.rglob(".*.part"):  # a killed write's temporary file (atomic writes)
        part.unlink(missing_ok=True)
    ran = [entry is not None for entry in results]
    rows: list[SweepRow] = []
    runs: list[PlottedRun] = []
    failed = 0
    for (label, _combo), entry in zip(combos, results):
        if entry is None:
            rows.append(SweepRow(label, [], "not run (the sweep was interrupted)"))
            continue
        finished: Finished | None = entry.result
        if finished is None:
            rows.append(SweepRow(label, [], entry.error))
            failed += 1
            continue
        rows.append(SweepRow(label, finished.metrics, entry.error))
        runs.append(PlottedRun(label, finished.result))
        failed += bool(entry.error)
    summary = {"scenario": sc.name, "paper": sc.study.paper, "notes": sc.study.notes,
               "algorithm": sc.experiment.algorithm,
               "status": "interrupted" if interrupted else "complete",
               **(extra or {}),
               "combinations": [{"label": label, "folder": folder if did and (rs.stage / folder).is_dir() else None,
                                 "ran": did, "error": err,
                                 "metrics": [m.as_dict() for m in metrics]}
                                for (label, metrics, err), folder, did in zip(rows, folders, ran)]}
    if runs:
        summary.update({k: v for k, v in run_info(sc, runs[0].result).items() if k in ("order", "order_reason")})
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
                                                      [r for r in runs if len(r.result.time)],
                                                      (extra or {}).get("overrides")))
        names.append("report.html")
    if make_plots and runs:
        drawn = [r for r in runs if len(r.result.time)]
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
    for row in rows:
        if row.error:
            print(f"vsj-cosim: error: combination {row.label}: {row.error}", file=sys.stderr)
    return 1 if failed else 0
