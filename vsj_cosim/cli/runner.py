"""`vsj-cosim run`: run a scenario (or its sweep) and write every output into one folder."""
from __future__ import annotations

import dataclasses
import functools
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..output import report
from ..output.atomic import write_text
from ..errors import SimulationError
from ..master.run import Result, compiled_loop_available, run_scenario
from ..output.progress import Progress
from ..output.results import _clean, run_info, write_metrics, write_resolved
from ..output.writers import write_results
from ..system.scenario import PlotSpec, Scenario
from ..study.sweep_dask import run_sweep_anywhere

if TYPE_CHECKING:
    from ..study.metrics import MetricResult


def say(msg: str = "") -> None:
    print(msg, flush=True)


def write_run(out: Path, sc: Scenario, result: Result, metrics: list[MetricResult], make_plots: bool,
              formats: tuple[str, ...] = ("csv",), quiet: bool = True, csv_stream=None) -> list[str]:
    """All outputs of one run into `out`; returns the file names written. csv_stream: results.csv as
    written during the run (output.csv_writer.StreamingCsv), finished here."""
    out.mkdir(parents=True, exist_ok=True)
    with Progress(f"writing {out.name}", total=len(result.time), unit="row", quiet=quiet) as bar:
        names = write_results(out, result, list(formats), sc.name, progress=bar, csv_stream=csv_stream)
    write_metrics(out / "metrics.json", sc, result, metrics)
    write_resolved(out / "scenario.resolved.toml", sc)
    names += ["metrics.json", "scenario.resolved.toml"]
    if make_plots and len(result.time):
        from ..output import plots  # noqa: PLC0415 - matplotlib only when plotting
        from ..output.decimate import for_plots  # noqa: PLC0415

        drawn = for_plots(result, [ref for spec in sc.plots for ref in spec.series])
        names += write_plots(out, sc.plots, lambda spec, path: plots.plot_run(spec, drawn, sc.name, path), quiet)
    remove_stale_plots(out, names)
    return names


def write_plots(out: Path, specs: list[PlotSpec], draw: Callable[[PlotSpec, Path], None],
                quiet: bool = True) -> list[str]:
    """draw(spec, path) for every plot of the scenario, each under its own file name; returns the names."""
    from ..output import plots  # noqa: PLC0415

    names = []
    with Progress("plots", total=len(specs), unit="plot", quiet=quiet) as bar:
        for i, spec in enumerate(specs):
            names.append(plots.file_name(spec, i))
            draw(spec, out / names[-1])
            bar.advance()
    return names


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


def remove_stale_plots(out: Path, written: list[str]) -> None:
    """Plots of an earlier run into the same folder would look like this run's: remove them."""
    for old in list(out.glob("fig*.png")) + list(out.glob("plot*.png")):
        if old.name not in written:
            old.unlink()


def folder_name(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", label).strip("_") or "run"


def unique_folders(labels: list[str]) -> list[str]:
    """Sub-folder names from labels; a clash after sanitizing gets a numeric suffix."""
    out: list[str] = []
    for label in labels:
        name, n = folder_name(label), 2
        base = name
        while name in out:
            name, n = f"{base}_{n}", n + 1
        out.append(name)
    return out


ENGINE_TEXT = {"c": "c (compiled stepping loop, vsj_cosim.master.fastloop)", "python": "python (pure-Python stepping loop)"}


def execute(sc: Scenario, out: Path, make_plots: bool = True, jobs: int | None = None, engine: str = "c",
            scheduler: str | None = None, ship_fmus: bool = False, formats: tuple[str, ...] = ("csv",),
            quiet: bool = False) -> int:
    """Run the scenario (a sweep: every combination, on this machine's cores or on the Dask scheduler
    at `scheduler`) and write every output under `out`; returns the exit status. formats: the results
    files (vsj_cosim.output.writers); quiet: no progress bars."""
    combos = sc.combinations()
    for line in report.header(sc, len(combos)):
        say(line)
    if engine == "c" and not compiled_loop_available(lambda msg: say(f"  {msg}")):
        engine = "python"  # said why; the workers of a sweep would fall back silently
    say(f"  engine: {ENGINE_TEXT[engine]}")
    if len(combos) == 1:
        if scheduler:
            say("  note: --scheduler applies to sweeps; this single run runs here")
        return _single(sc, out, make_plots, engine, formats, quiet)
    where = f"Dask scheduler {scheduler}" + (" (FMUs shipped)" if ship_fmus else "") if scheduler else \
        f"local worker processes ({jobs or 'one per core'})"
    say(f"  sweep runs on: {where}")
    return _sweep(sc, combos, out, make_plots, jobs, engine, scheduler, ship_fmus, formats, quiet)


def _csv_stream(out: Path, sc: Scenario):
    """results.csv written from the compiled loop's record while it steps (on the second core)."""
    from ..output.csv_writer import StreamingCsv  # noqa: PLC0415

    out.mkdir(parents=True, exist_ok=True)
    return StreamingCsv(out / "results.csv", list(sc.record), {r: sc.unit(r) for r in sc.record},
                        sc.start_time, sc.step)


def _import_in_background(module: str):
    """Import `module` (matplotlib: about half a second) on a helper thread while the compiled loop,
    which releases the GIL, steps; returns the thread, to be joined after the run."""
    import importlib  # noqa: PLC0415
    import threading  # noqa: PLC0415

    def target() -> None:
        try:
            importlib.import_module(module)
        except Exception:  # noqa: BLE001 - the plotting code imports it again and reports the error there
            pass

    thread = threading.Thread(target=target, name="vsj-cosim-import", daemon=True)
    thread.start()
    return thread


def _single(sc: Scenario, out: Path, make_plots: bool, engine: str, formats: tuple[str, ...] = ("csv",),
            quiet: bool = False) -> int:
    bar = Progress(f"stepping {sc.name}", total=sc.n_steps, unit="step", quiet=quiet)
    stream = _csv_stream(out, sc) if "csv" in formats and engine == "c" else None
    prefetch = _import_in_background("vsj_cosim.output.plots") if make_plots and sc.plots and engine == "c" else None
    try:
        result = run_scenario(sc, progress=bar, engine=engine, stream=stream.feed if stream else None)
        error = ""
    except SimulationError as exc:
        result, error = exc.partial, str(exc)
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
    if result is None:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print("  nothing was recorded (the failure happened before the first sample)", file=sys.stderr)
        return 1
    metrics = metrics_of(sc, result, quiet)
    names = write_run(out, sc, result, metrics, make_plots, formats, quiet, csv_stream=stream)
    say(f"  run: {result.steps} steps in {result.wall_time:.2f} s wall time ({result.engine} loop)"
        + (f", {result.warnings} FMU warning(s)" if result.warnings else ""))
    if metrics:
        say("metrics (paper values beside ours):")
        for line in report.metrics_table(metrics):
            say(line)
    say(f"wrote {out}/: {', '.join(names)}")
    if error:
        print(f"vsj-cosim: error: {error}", file=sys.stderr)
        print(f"  the {len(result.time)} rows recorded up to the failure are in {out / 'results.csv'} "
              "(metrics.json says status \"failed\")", file=sys.stderr)
        return 1
    return 0


def finish_combination(out: Path, folders: list[str], make_plots: bool, formats: tuple[str, ...], index: int,
                       label: str, combo: Scenario, result: Result | None, error: str):
    """A sweep worker's last step for one combination: its sub-folder's files written where it ran;
    returns (metrics, the result reduced to the plotted series) or None when nothing was recorded."""
    if result is None:
        return None
    metrics = metrics_of(combo, result)
    write_run(out / folders[index], combo, result, metrics, make_plots, formats)
    if not make_plots:  # the summary needs the run's order, not its samples
        return metrics, dataclasses.replace(result, time=result.time[:1].copy(), values={}, units={})
    from ..output.decimate import for_plots  # noqa: PLC0415

    return metrics, for_plots(result, [ref for spec in combo.plots for ref in spec.series])


def _sweep(sc: Scenario, combos, out: Path, make_plots: bool, jobs: int | None, engine: str,
           scheduler: str | None, ship_fmus: bool, formats: tuple[str, ...] = ("csv",), quiet: bool = False) -> int:
    folders = unique_folders([label for label, _sc in combos])
    with Progress(f"sweep {sc.name}", total=len(combos), unit="run", quiet=quiet, delay=0.0) as bar:
        results = run_sweep_anywhere(combos, scheduler=scheduler, jobs=jobs, engine=engine, ship_fmus=ship_fmus,
                                     progress=lambda done, n, label: bar.advance(detail=label),
                                     finish=functools.partial(finish_combination, out, folders, make_plots,
                                                              formats))
    rows, runs, failed = [], [], 0
    for (label, _combo), (_l, finished, error) in zip(combos, results):
        if finished is None:
            rows.append((label, [], error))
            failed += 1
            continue
        metrics, result = finished
        rows.append((label, metrics, error))
        runs.append((label, result))
        failed += bool(error)
    summary = {"scenario": sc.name, "paper": sc.paper, "notes": sc.notes, "algorithm": sc.algorithm,
               "combinations": [{"label": label, "folder": folder, "error": err,
                                 "metrics": [m.as_dict() for m in metrics]}
                                for (label, metrics, err), folder in zip(rows, folders)]}
    if runs:
        summary.update({k: v for k, v in run_info(sc, runs[0][1]).items() if k in ("order", "order_reason")})
    write_text(out / "summary.json", json.dumps(_clean(summary), indent=2) + "\n")
    write_text(out / "summary.txt", "\n".join(report.sweep_table(rows)) + "\n")
    write_resolved(out / "scenario.resolved.toml", sc)
    names = ["summary.json", "summary.txt", "scenario.resolved.toml"]
    if make_plots and runs:
        drawn = [r for r in runs if len(r[1].time)]
        from ..output import plots  # noqa: PLC0415

        names += write_plots(out, sc.plots, lambda spec, path: plots.plot_sweep(spec, drawn, sc.name, path), quiet)
    remove_stale_plots(out, names)
    say("metrics per combination:")
    for line in report.sweep_table(rows):
        say(line)
    say(f"wrote {out}/: {', '.join(names)} and one sub-folder per combination")
    for label, _m, err in rows:
        if err:
            print(f"vsj-cosim: error: combination {label}: {err}", file=sys.stderr)
    return 1 if failed else 0
