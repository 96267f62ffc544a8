"""The master's side of the compiled stepping loop (engine "c", vsj_cosim.master.fastloop): whether it can be
loaded, running it with progress reports from a helper thread, and moving its record and warning
count into the run's own."""
from __future__ import annotations

import contextlib
import ctypes
import os
import select
import signal
import threading
from typing import Callable, Iterator

import numpy as np

from ..fmi.log import FmuLog
from .step_python import LoopEnd, StepFailure, not_converged
from ..fmi.types import ERROR, STEPPED
from ..system.scenario import Scenario
from ..fmi.slaves import LoadedInstance
from .adaptive import coupling_slots
from .layout import Layout
from .strings import StringFailure

PROGRESS_INTERVAL = 0.1  # s between progress reports while the compiled loop runs

_COMPILED: list[str | None] = []  # [] = not tried yet; [None] = available; [reason] = not available


def compiled_loop_available(log: Callable[[str], None] | None = None) -> bool:
    """Whether the compiled loop can be loaded (compiling it on first use); says once why not."""
    if not _COMPILED:
        from .fastloop import FastLoopBuildError, load_library  # noqa: PLC0415 - compiles on first use

        try:
            load_library()
            _COMPILED.append(None)
        except (FastLoopBuildError, OSError) as exc:
            _COMPILED.append(str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__)
            if log is not None:
                log(f"note: the compiled stepping loop is not available ({_COMPILED[0]}); "
                    "using the Python loop (--engine python)")
    return _COMPILED[0] is None


# Fill of a record array that is read while the compiled loop writes it: a NaN with a payload that no
# arithmetic produces (computations give the quiet NaN 0x7ff8...), so a written NaN is never taken for it.
UNWRITTEN_BITS = np.uint64(0x7FF4_5653_4A00_0001)


def unwritten(shape: tuple[int, int]) -> np.ndarray:
    out = np.empty(shape, dtype=np.float64)
    out.view(np.uint64).fill(UNWRITTEN_BITS)  # through the integer view: a float fill could quiet the NaN
    return out


def rows_complete(values: np.ndarray) -> int:
    """Leading rows of an unwritten() record array that the compiled loop has finished writing: those
    before the first row whose last column is still unwritten, less one (the loop writes a row's
    values in one go between FMU calls, not necessarily in column order)."""
    if values.shape[1] == 0:
        return 0
    last = values[:, -1].view(np.uint64)
    lo, hi = 0, len(last)
    while lo < hi:
        mid = (lo + hi) // 2
        if last[mid] == UNWRITTEN_BITS:
            hi = mid
        else:
            lo = mid + 1
    return max(lo - 1, 0)


def rows_written(values: np.ndarray) -> int:
    """Leading rows of a NaN-prefilled record array that the compiled loop has written (it writes row
    after row). A row counts as written when any of its values is not NaN; used for progress only."""
    lo, hi = 0, len(values)
    while lo < hi:
        mid = (lo + hi) // 2
        if np.isnan(values[mid]).all():
            hi = mid
        else:
            lo = mid + 1
    return lo


class _ProgressWatcher(threading.Thread):
    """Reports progress while the compiled loop, which releases the GIL, writes the record array, and
    hands the rows written so far to `stream` (e.g. results.csv written while stepping, on another core)."""

    def __init__(self, values: np.ndarray, n_steps: int, progress: Callable[[float], None] | None,
                 stream: Callable[[np.ndarray, int], None] | None = None):
        super().__init__(name="vsj-cosim-progress", daemon=True)
        self.values, self.n_steps, self.progress, self.stream = values, n_steps, progress, stream
        self.finished = threading.Event()

    def run(self) -> None:
        while not self.finished.wait(PROGRESS_INTERVAL):
            if self.progress is not None:
                done = max(rows_written(self.values) - 1, 0)
                self.progress(min(done / max(self.n_steps, 1), 1.0))
            if self.stream is not None:
                self.stream(self.values, rows_complete(self.values))

    def stop(self) -> None:
        self.finished.set()
        self.join()


@contextlib.contextmanager
def sigint_to_flag() -> Iterator[ctypes.c_int | None]:
    """While the compiled loop runs (it holds no GIL, so no Python handler can run), Ctrl-C sets a C int the
    loop reads after every step: Python's C-level handler writes the signal number to the wakeup fd, a thread
    reading it sets the int. Yields None (Ctrl-C as before) off the main thread or where SIGINT is not
    Python's default (e.g. ignored in a sweep's worker)."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield None
        return
    flag = ctypes.c_int(0)
    r, w = os.pipe()
    os.set_blocking(w, False)
    done = threading.Event()

    def forward() -> None:
        while not done.is_set():
            ready, _, _ = select.select([r], [], [], 0.5)
            if ready and signal.SIGINT in os.read(r, 64):
                flag.value = 1

    def note(_sig, _frame) -> None:  # runs once the loop has returned: the flag already tells it
        flag.value = 1

    old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    old_handler = signal.signal(signal.SIGINT, note)
    thread = threading.Thread(target=forward, name="vsj-cosim-sigint", daemon=True)
    thread.start()
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, old_handler)
        signal.set_wakeup_fd(old_fd)
        done.set()
        try:
            os.write(w, b"\0")  # wake the thread now rather than at its next timeout
        except OSError:
            pass
        thread.join()
        os.close(r)
        os.close(w)


def run_compiled(scenario: Scenario, seq: list[LoadedInstance], lay: Layout,
                 progress: Callable[[float], None] | None, log: FmuLog,
                 stream: Callable[[np.ndarray, int], None] | None = None, loop_slots: dict | None = None) -> LoopEnd:
    """Step in vsj_cosim.master.fastloop (same calls as vsj_cosim.master.step_python); its record becomes
    lay.numeric. Raises StepFailure (after keeping the rows recorded until then).
    stream(record, n) is called from a helper thread with the first n rows of the record complete
    (float64, columns as the numeric record); the rows after the last call are the caller's business."""
    from .fastloop import LoopError, LoopOptions, NotConverged, run_compiled_plan  # noqa: PLC0415

    exp, options = scenario.experiment, scenario.options
    n_steps = exp.n_steps
    width = len(lay.plan.columns)
    watched = (progress is not None or stream is not None) and width > 0
    out = unwritten((n_steps + 1, width)) if watched else None
    watcher = _ProgressWatcher(out, n_steps, progress, stream) if watched else None
    if watcher is not None:
        if stream is not None:  # the array, before the first step (an isolated run's guard keeps rows from row 0)
            stream(out, 0)
        watcher.start()
    failure: list[StringFailure] = []
    hook = _string_hook(lay.strings, failure) if lay.strings is not None else None
    try:
        with sigint_to_flag() as stop:
            res = run_compiled_plan([rt.slave for rt in seq], lay.plan, range(len(seq)), LoopOptions(
                start_time=exp.start_time, step=exp.step, n_steps=n_steps, out=out,
                check_nonfinite=options.on_nonfinite == "stop", table_values=lay.table_rows, hook=hook,
                real_time=options.real_time or 0.0, stop=stop, iterate=_iterate(scenario, loop_slots),
                adaptive=_adaptive(scenario, lay)))
    except NotConverged as nc:
        _count_warnings(log, nc.n_warnings)
        lay.numeric = nc.values
        raise StepFailure("", "experiment.iterate", nc.time, ERROR, nc.steps_done + 1,
                          not_converged(exp.iterate, nc.time, nc.change, STEPPED[nc.store])) from None
    except LoopError as err:
        _count_warnings(log, err.n_warnings)
        lay.numeric = err.values
        if failure:
            f = failure[0]
            raise StepFailure(seq[f.position].name, f.function, err.time, f.status, err.steps_done + 1) from None
        raise StepFailure(seq[err.instance].name, err.function, err.time, err.status, err.steps_done + 1) from None
    finally:
        if watcher is not None:
            watcher.stop()
    _count_warnings(log, res.n_warnings)
    lay.numeric = res.values
    done = len(res.time) - 1
    if res.status == "terminated":
        return LoopEnd(done, "terminated", seq[res.instance].name, res.at_time, adaptive=res.adaptive)
    if res.status == "nonfinite":
        return LoopEnd(done, "nonfinite", time=res.at_time, store_index=res.store_index)
    # As the Python loop reports it: rows 0 .. done are complete. A Ctrl-C that reached the flag only after the
    # loop's last check (the forwarding thread polls) is an interrupt all the same, not a silent exit 0.
    if res.status == "interrupted" or (res.status == "complete" and stop is not None and stop.value):
        return LoopEnd(done, "interrupted", time=exp.start_time + done * exp.step)
    return LoopEnd(done, pacing=res.pacing, adaptive=res.adaptive)


def _iterate(scenario: Scenario, loop_slots: dict | None):
    """LoopOptions.iterate of a scenario with [experiment.iterate] and algebraic loops (else None: nothing iterated)."""
    spec = scenario.experiment.iterate
    if spec is None or not loop_slots:
        return None
    slots = [(STEPPED.index(t), int(i)) for t, idx in loop_slots.items() for i in idx]
    return spec.tolerance, spec.max_iterations, slots


def _adaptive(scenario: Scenario, lay: Layout):
    """LoopOptions.adaptive of a scenario with [experiment.adaptive] (else None)."""
    spec = scenario.experiment.adaptive
    if spec is None:
        return None
    return spec.tolerance, spec.min_step, spec.max_step, [int(i) for i in coupling_slots(lay)]


def _string_hook(strings, failure: list):
    """The compiled loop's String hook (fastloop.h): the exchange in Python, a failure kept for the caller."""
    calls = (lambda oi, _row: strings.push(oi), lambda oi, _row: strings.fetch(oi),
             lambda _oi, row: strings.record(row))

    def hook(phase: int, oi: int, row: int) -> int:
        try:
            calls[phase](oi, row)
            return 0
        except StringFailure as exc:
            failure.append(exc)
            return 1
    return hook


def _count_warnings(log: FmuLog, n: int) -> None:
    """The compiled loop counts fmi2Warning returns without their instance or time."""
    if n:
        log.log(f"warning: {n} fmi2 call(s) returned fmi2Warning during the stepping loop "
                "(--engine python reports each one's instance and time)")
        log.warnings["(stepping loop)"] = log.warnings.get("(stepping loop)", 0) + n
