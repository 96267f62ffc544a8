"""The observer seam of a run (libcosim's observer): what vsj_cosim.master.run.run_scenario tells the objects
passed as `observers=` while it runs. Writers (vsj_cosim.output.observers), metrics (vsj_cosim.study.metrics.
MetricsObserver) and a user's own code plug in here, without the command line's folder logic.

An observer subclasses Observer and overrides what it needs; the others are no-ops. The stepping loop pays only
for what is overridden: rows_recorded and steps_done are called from the compiled loop's watcher thread
(about every 0.1 s, vsj_cosim.master.step_compiled), and a run whose observers override neither starts no
watcher for them, so observing costs the loop nothing.

  run_started(start)           once, after initialization, before the first step (start: RunStart)
  steps_done(fraction)         progress while stepping, and 1.0 at the end of a run that ran to its end
  rows_recorded(record, n)     the first n rows of the numeric record are final (engine "c" only: the Python
                               loop's record is per type until the run ends); record[k, j] is row k (t_k =
                               start_time + k * step) of column start.columns[j], a float64 (Integer and
                               Boolean values as exact doubles). Called from a helper thread: keep it short
                               or release the GIL.
  run_ended(result)            once, if run_started was called: with the run's result (vsj_cosim.result.
                               RunResult; a failed or interrupted run's partial result, result.status says
                               which), or None when it ended with an exception that is not a failure of the
                               run (e.g. MemoryError). A failure is raised as usual after it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

if TYPE_CHECKING:
    import numpy as np

    from ..result import RunResult


@dataclass(frozen=True)
class RunStart:
    """What an observer learns before the first step. record: every recorded "inst.var", in the result's order;
    columns: those in the numeric record rows_recorded hands over (the record without its Strings); units by
    name ("" if none); times in s; engine: the stepping loop that runs ("c" or "python", after any fallback)."""
    scenario: str
    record: tuple[str, ...]
    columns: tuple[str, ...]
    units: dict[str, str]
    start_time: float
    step: float
    n_steps: int
    engine: str

    @property
    def streamed(self) -> bool:
        """Whether rows_recorded will be called with every recorded column (engine "c", no String recorded)."""
        return self.engine == "c" and self.columns == self.record


class Observer:
    """The base of every observer: no-op methods, overridden as needed (see the module's docstring)."""

    def run_started(self, start: RunStart) -> None:
        pass

    def steps_done(self, fraction: float) -> None:
        pass

    def rows_recorded(self, record: np.ndarray, n_complete: int) -> None:
        pass

    def run_ended(self, result: RunResult | None) -> None:
        pass


def _overrides(observer: Observer, method: str) -> bool:
    return getattr(type(observer), method, None) is not getattr(Observer, method)


def progress_to(progress: Callable[[float], None] | None, observers: Sequence[Observer]
                ) -> Callable[[float], None] | None:
    """One progress callback: `progress` and every observer's steps_done (None if there is neither)."""
    calls = ([progress] if progress is not None else []) + \
        [o.steps_done for o in observers if _overrides(o, "steps_done")]
    if len(calls) <= 1:
        return calls[0] if calls else None

    def report(fraction: float) -> None:
        for call in calls:
            call(fraction)
    return report


def stream_to(stream: Callable[[np.ndarray, int], None] | None, observers: Sequence[Observer]
              ) -> Callable[[np.ndarray, int], None] | None:
    """One stream callback for the compiled loop: `stream` and every observer's rows_recorded."""
    calls = ([stream] if stream is not None else []) + \
        [o.rows_recorded for o in observers if _overrides(o, "rows_recorded")]
    if len(calls) <= 1:
        return calls[0] if calls else None

    def feed(record: np.ndarray, n_complete: int) -> None:
        for call in calls:
            call(record, n_complete)
    return feed
