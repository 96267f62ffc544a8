"""One run's result folder as an observer of the run: the results files (vsj_cosim.output.formats, results.csv
streamed while the compiled loop steps), the plots' decimation (found while it steps too), then when the run
ends the metrics, metrics.json, scenario.resolved.toml, the PNG figures and report.html.

`vsj-cosim run` and the Python API (vsj_cosim.api.write_result_set, Simulation.run(out=...)) write a run's
folder through here, so both write the same files byte for byte. The metrics are evaluated by the function
given (vsj_cosim.study.metrics: a layer above this one; vsj_cosim.api.folder_observer passes it).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..master.observer import Observer, RunStart
from .plot_specs import plotted, run_plots
from .progress import Progress
from .results import write_metrics, write_resolved
from .writers import results_files

if TYPE_CHECKING:
    import threading

    import numpy as np

    from ..result import MetricResult, RunResult
    from ..system.scenario import PlotSpec, Scenario

Place = Callable[[str], Path]  # a file name -> its checked path inside the result set
Evaluate = Callable[[list, "RunResult"], list["MetricResult"]]  # (metric specs, result) -> their values
RUN_FILES = ("metrics.json", "scenario.resolved.toml")  # beside the results files of every run
REPORT_FILE = "report.html"  # a run's page, written with its figures
REPORT_PAGE = object()  # the plot pool's job that writes the page (it stands where a figure's PlotSpec would)

# A long run's figures are drawn in two processes: matplotlib costs about 0.1 s a figure whatever the run's
# length, which made plotting the larger part of a 1M-step run's time after stepping. Below this many rows
# forking costs more than it saves.
PARALLEL_PLOT_ROWS = 200_000


@dataclass(frozen=True)
class OutputOptions:
    """What a run's folder holds: the results files of `formats` (vsj_cosim.output.writers), and with `plots`
    the PNG figures and report.html. quiet: no progress bars. parallel_plots: a long run's figures are begun by a
    forked helper (output.plot_pool) while this process writes the other files."""
    formats: tuple[str, ...] = ("csv",)
    plots: bool = True
    quiet: bool = True
    parallel_plots: bool = False


@dataclass
class FolderFiles:
    """What a run's folder received: the file names written, in order, and the metrics evaluated."""
    names: list[str] = field(default_factory=list)
    metrics: list[MetricResult] = field(default_factory=list)


class RunFolder(Observer):
    """Every output of one run of `sc`, each at place(name). As an observer (run_scenario(observers=[...])) it
    streams while the compiled loop steps and writes the rest when the run ends, also for a failed run's rows
    (an interrupted run's without figures: its rows are not the run the figures would claim); without a result
    it leaves no file. write(result) does the same for a result at hand (a sweep worker's). combination: the
    sweep label shown in the figures and the page; extra: keys added to metrics.json ("overrides")."""

    def __init__(self, place: Place, sc: Scenario, options: OutputOptions, evaluate: Evaluate,
                 combination: str = "", extra: dict | None = None):
        self.place, self.sc, self.options, self.evaluate = place, sc, options, evaluate
        self.combination, self.extra = combination, extra
        self.files = results_files(place, options.formats, sc.name)  # placed now: a stream opens at run start
        self.written: FolderFiles | None = None  # once the run ended with a result
        self._envelope = None
        self._prefetch: threading.Thread | None = None

    def run_started(self, start: RunStart) -> None:
        for f in self.files:
            f.run_started(start)
        if self.options.plots and run_plots(self.sc) and start.engine == "c":
            self._envelope = _envelope(self.sc, start)
            if self._envelope is not None:
                self._prefetch = _import_in_background("vsj_cosim.output.plots", "warm_up")

    def rows_recorded(self, record: np.ndarray, n_complete: int) -> None:
        for f in self.files:
            f.rows_recorded(record, n_complete)
        if self._envelope is not None:
            self._envelope.feed(record, n_complete)

    def run_ended(self, result: RunResult | None) -> None:
        prefetch, self._prefetch = self._prefetch, None
        if prefetch is not None:
            prefetch.join()
        if result is None:
            for f in self.files:
                f.abort()
            return
        plots = self.options.plots and result.status != "interrupted"
        keep = self._envelope.indices(result, plotted(self.sc)) if self._envelope is not None and plots else None
        self.write(result, plot_rows=keep)

    def write(self, result: RunResult, plot_rows: np.ndarray | None = None) -> FolderFiles:
        """All outputs of the run, from its result. plot_rows: the rows the figures keep, found while stepping
        (output.decimate.StreamingEnvelope), if they were."""
        sc, options, place = self.sc, self.options, self.place
        plots = options.plots and result.status != "interrupted"
        taken = [f.file for f in self.files] + list(RUN_FILES) + [REPORT_FILE]
        metrics = self._metrics(result)  # before the plot helper forks: the report page, one of its jobs, shows them
        plotting = self._plot_pool(result, taken, options.parallel_plots and len(result.time) >= PARALLEL_PLOT_ROWS,
                                   plot_rows, metrics) if plots else None
        try:
            with Progress("writing results", total=len(result.time), unit="row", quiet=options.quiet) as bar:
                for f in self.files:
                    f.finish(result, bar)
            names = [f.file for f in self.files]
            write_metrics(place("metrics.json"), sc, result, metrics, self.extra)
            write_resolved(place("scenario.resolved.toml"), sc)
            names += list(RUN_FILES)
            if plotting is not None:
                with Progress("plots", total=len(plotting.jobs), unit="plot", quiet=options.quiet) as bar:
                    plotting.finish(bar.advance)
                names += [path.name for spec, path in plotting.jobs if spec is not REPORT_PAGE]
            elif plots:  # no figure to draw: the page alone
                self._report(result, metrics, place(REPORT_FILE))
            if plots:  # the page is a figure of the run too (--no-plot leaves it out)
                names.append(REPORT_FILE)
        finally:
            if plotting is not None:
                plotting.close()
        self.written = FolderFiles(names, metrics)
        return self.written

    def _metrics(self, result: RunResult) -> list[MetricResult]:
        """The scenario's metrics; none for a run that failed before its first step (one row)."""
        if len(result.time) <= 1:
            return []
        specs = self.sc.study.metrics
        with Progress("metrics", total=len(specs), unit="metric", quiet=self.options.quiet) as bar:
            out = []
            for spec in specs:
                out += self.evaluate([spec], result)
                bar.advance()
            return out

    def _report(self, result: RunResult, metrics: list[MetricResult], path: Path) -> None:
        from .report_html import write_report  # noqa: PLC0415

        write_report(path, self.sc, result, metrics, self.combination,
                     (self.extra or {}).get("overrides"))

    def _plot_pool(self, result: RunResult, taken: list[str], parallel: bool, rows, metrics: list[MetricResult]):
        """The run's figures and its report page as a PlotPool (none for a run without rows or plots), the helper
        forked already. The page is the first job: on a long run the helper writes it (about 0.5 s for 1M rows)
        while this process writes the results files, then both draw the figures."""
        sc = self.sc
        specs = run_plots(sc)
        if not len(result.time) or not specs:
            return None
        from . import plots  # noqa: PLC0415 - matplotlib only when plotting
        from .decimate import for_plots  # noqa: PLC0415

        drawn: list[RunResult] = []  # decimated on first use: by the helper while this process writes the results

        def draw(spec: PlotSpec, path: Path) -> None:
            if spec is REPORT_PAGE:
                self._report(result, metrics, path)
                return
            if not drawn:
                drawn.append(for_plots(result, plotted(sc), keep=rows))
            plots.plot_run(spec, drawn[0], sc.name, path, self.combination)
        return plot_pool(self.place, specs, taken, draw, parallel, first=[(REPORT_PAGE, self.place(REPORT_FILE))])


def plot_pool(place: Place, specs: list[PlotSpec], taken: list[str], draw: Callable[[PlotSpec, Path], None],
              parallel: bool, first: list | None = None):
    """draw(spec, path) for every figure, each under its own file name (none of `taken`), as a PlotPool; the jobs
    `first` (other files of the run drawn by the same draw) go before the figures."""
    from . import plots  # noqa: PLC0415
    from .plot_pool import PlotPool  # noqa: PLC0415

    names = plots.file_names(specs, {n.lower() for n in taken})
    jobs = [(spec, place(name)) for spec, name in zip(specs, names)]  # paths checked here
    return PlotPool(draw, [*(first or []), *jobs], parallel)


def _envelope(sc: Scenario, start: RunStart):
    """The plots' decimation (output.decimate) done while the compiled loop steps; None where the loop's
    record is not the result row for row (record_interval) or a plotted series is not in it."""
    from .decimate import StreamingEnvelope, series_of  # noqa: PLC0415

    columns = {ref: j for j, ref in enumerate(start.columns)}
    refs = series_of(plotted(sc), sc.experiment.record)
    if sc.experiment.record_every != 1 or not refs or not all(r in columns for r in refs):
        return None
    return StreamingEnvelope([columns[r] for r in refs], sc.experiment.n_steps + 1)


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
