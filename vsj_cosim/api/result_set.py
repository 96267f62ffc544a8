"""A run's result set from Python, the folder `vsj-cosim run` writes: results files, metrics.json,
scenario.resolved.toml, the figures, report.html and the manifest, swapped in whole when complete
(vsj_cosim.output.resultset). `vsj-cosim run` writes its single runs through run_into_folder too, and a sweep
worker each combination's folder through folder_observer, so the files are the same byte for byte.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from ..errors import SimulationError
from ..output.run_folder import FolderFiles, OutputOptions, Place, RunFolder

if TYPE_CHECKING:
    from ..master.observer import Observer
    from ..output.resultset import ResultSet
    from ..result import RunResult
    from ..system.scenario import Scenario

INTERRUPTED_SUFFIX = "-interrupted"  # an interrupted run's rows never replace a complete set: a sibling folder


def folder_observer(place: Place, sc: Scenario, options: OutputOptions = OutputOptions(), combination: str = "",
                    extra: dict | None = None) -> RunFolder:
    """The observer that writes one run's outputs, each at place(name), the scenario's metrics evaluated by
    vsj_cosim.study.metrics (the registered outputs: output/run_folder.py, the formats: output/formats/)."""
    from ..study.metrics import evaluate_all  # noqa: PLC0415

    return RunFolder(place, sc, options, evaluate_all, combination, extra)


def placer(rs: ResultSet, sub: str = "") -> Place:
    """Checked paths inside the result set (in its sub-folder `sub`, if given)."""
    return lambda name: rs.path(f"{sub}/{name}" if sub else name)


@dataclass(frozen=True)
class FolderRun:
    """One run written into a result set: its result (None if it failed before its first sample), the files
    and metrics written (None with no result), and the failure that ended it (None if it ran to its end)."""
    result: RunResult | None
    files: FolderFiles | None
    failure: SimulationError | None

    @property
    def interrupted(self) -> bool:
        from ..master.run import Interrupted  # noqa: PLC0415

        return isinstance(self.failure, Interrupted)


def run_into_folder(sc: Scenario, rs: ResultSet, options: OutputOptions, *, engine: str = "c",
                    observers: Sequence[Observer] = (), extra: dict | None = None,
                    progress: Callable[[float], None] | None = None,
                    log: Callable[[str], None] | None = None) -> FolderRun:
    """Run `sc` and write its outputs into the result set `rs`, committed when something was recorded (an
    interrupted run's rows into `<folder>-interrupted`, without figures); a failure of the run is returned,
    not raised. observers: told before the folder's writers (e.g. a progress bar, closed before they write)."""
    from ..master.run import run_scenario  # noqa: PLC0415

    folder = folder_observer(placer(rs), sc, options, extra=extra)
    try:
        result, failure = run_scenario(sc, progress=progress, log=log, engine=engine,
                                       observers=[*observers, folder]), None
    except SimulationError as exc:
        result, failure = exc.partial, exc
    run = FolderRun(result, folder.written, failure)
    if run.files is not None:
        if run.interrupted:
            rs.divert(INTERRUPTED_SUFFIX)
        rs.commit()
    return run


def write_result_set(sc: Scenario, out: Path | str, *, engine: str = "c", formats: Sequence[str] = ("csv",),
                     plots: bool = True, observers: Sequence[Observer] = (),
                     progress: Callable[[float], None] | None = None,
                     log: Callable[[str], None] | None = None) -> RunResult:
    """Run `sc` and write the folder `out` as `vsj-cosim run --out` does (replaced as a whole once the run has
    ended; a failed run's rows are written too, then its SimulationError is raised). Returns the result.
    progress(fraction) and log(message) as for Simulation.run."""
    from ..output.resultset import ResultSet  # noqa: PLC0415
    from ..output.writers import check_available, parse_formats  # noqa: PLC0415

    names = parse_formats(list(formats))
    check_available(names)
    rs = ResultSet(Path(out))
    try:
        run = run_into_folder(sc, rs, OutputOptions(tuple(names), plots, quiet=True, parallel_plots=True),
                              engine=engine, observers=observers, progress=progress, log=log)
    finally:
        rs.discard()  # a failure before anything was written leaves the folder as it was
    if run.failure is not None:
        raise run.failure
    assert run.result is not None
    return run.result
