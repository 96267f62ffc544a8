"""Progress of the long phases of a command (building, stepping, writing, metrics, plots, a sweep's
post-processing) on stderr, drawn by tqdm: a bar with the rate and the time left, redrawn in place.

It appears only for a phase still running after DELAY seconds, only when stderr is a terminal (a log
file or a pipe gets none), and never with quiet=True (`--quiet`). tqdm earns its place over the
hand-written bar it replaced: terminal width, rate and ETA smoothing, redraw throttling and safe
updates from the compiled loop's watcher thread come with it, for one small pure-Python package.
"""
from __future__ import annotations

import sys
from typing import IO

from ..master.observer import Observer

DELAY = 1.0  # s: shorter phases show nothing


class Progress:
    """One phase: `bar(fraction)` sets how far it is (0..1, e.g. run_scenario's progress callback),
    `bar.advance(n)` counts n more of `total` items; `done()` (or leaving a with-block) ends it."""

    def __init__(self, label: str, total: int | None = None, unit: str = "", quiet: bool = False,
                 stream: IO | None = None, delay: float = DELAY, mininterval: float = 0.1):
        stream = stream or sys.stderr
        self.total = total
        self.bar = None
        if quiet or not (hasattr(stream, "isatty") and stream.isatty()):
            return
        from tqdm import tqdm  # noqa: PLC0415 - only when a terminal will show it

        # no monitor thread: it only retunes bars that stall, and it warns (TqdmSynchronisationWarning)
        # when bars open and close while it looks at them, as ours do from the stepping loop's watcher
        tqdm.monitor_interval = 0
        if total is None:  # a fraction: shown as a percentage
            self.bar = tqdm(total=100.0, desc=label, file=stream, delay=delay, leave=False, unit="%",
                            mininterval=mininterval, bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]")
        else:
            self.bar = tqdm(total=total, desc=label, file=stream, delay=delay, leave=False, unit=unit or "it",
                            mininterval=mininterval)

    @property
    def shown(self) -> bool:
        return self.bar is not None

    def __call__(self, fraction: float, detail: str = "") -> None:
        if self.bar is None:
            return
        target = max(0.0, min(fraction, 1.0)) * (100.0 if self.total is None else self.total)
        if self.total is not None:
            target = int(target)  # whole steps or rows
        if detail:
            self.bar.set_postfix_str(detail, refresh=False)
        self.bar.update(target - self.bar.n)

    def advance(self, n: int = 1, detail: str = "") -> None:
        if self.bar is None:
            return
        if detail:
            self.bar.set_postfix_str(detail, refresh=False)
        self.bar.update(n)

    def done(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *_exc) -> None:
        self.done()


class StepProgress(Observer):
    """The stepping phase's bar as an observer of the run: it follows steps_done and is closed when the run
    ends, before the observers after it (the result folder's writers) show their own phases."""

    def __init__(self, bar: Progress):
        self.bar = bar

    def steps_done(self, fraction: float) -> None:
        self.bar(fraction)

    def run_ended(self, result) -> None:
        self.bar.done()
