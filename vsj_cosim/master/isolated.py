"""Running a single run's whole work in a child process, so that a crash inside a third-party FMU (SIGSEGV, abort,
exit() in its doStep) is reported with the instance, the time and the rows so far instead of ending the program
without a word (issue 25).

    outcome = run_isolated(scenario, work)   # work() -> exit status, run in a forked child
    # an int: the child's exit status (it wrote its result set itself); a Crash: the child died

The child does everything the run would do in this process (stepping, writing the result set, printing), so a
run that does not crash costs only the fork. Its run_scenario is given child_observers(): they tell the crash
guard (vsj_cosim.fmi.crashguard) the record array the compiled loop writes and the time reached (the Python loop's
per-type records are told to it as they are laid out: _watch_python_records); when the child dies, the guard has
written the signal, the shared objects on the call stack (the first FMU binary among them names the instance) and
the records' bytes, from which Crash.partial rebuilds the rows complete at the crash.

Signals: the child runs in a process group of its own and dies with this process (PR_SET_PDEATHSIG); a Ctrl-C
(or `kill -INT` of this process) is passed on to it once, and it stops its run as it would in this process.
Our own FMUs are trusted and run here (wanted()); a third-party FMU runs isolated unless told otherwise."""
from __future__ import annotations

import ctypes
import io
import os
import pickle
import signal
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..fmi import crashguard, fmus
from ..fmi.types import base_type
from ..result import RunResult
from ..system.scenario import Scenario
from .observer import Observer
from .plan import numeric_record

PR_SET_PDEATHSIG = 1  # linux/prctl.h

# Set in the child only: run_scenario's observers there (child_observers()).
_IN_CHILD: list[Observer] = []


def foreign_instances(scenario: Scenario) -> list[str]:
    """The instances whose FMU is not one of our builds (an FMU file the user named, an SSP's component)."""
    ours = fmus.own_fmu_path("VSJPlant").parent.parent  # the per-user build folder: fmus/fmi2, fmus/fmi3, ...
    out = []
    for name, spec in scenario.system.instances.items():
        path = Path(spec.fmu).resolve()
        if not (path.parent.parent == ours.resolve() and path.stem in fmus.own_fmu_names()):
            out.append(name)
    return out


def wanted(scenario: Scenario, isolate: bool | None) -> bool:
    """Whether to run isolated: as asked (--isolate / --no-isolate), else when a third-party FMU is in the run.
    Needs fork (POSIX)."""
    if not hasattr(os, "fork"):
        return False
    return bool(foreign_instances(scenario)) if isolate is None else isolate


def child_observers() -> list[Observer]:
    """The observers to give run_scenario: the crash guard's in an isolated child, none elsewhere."""
    return list(_IN_CHILD)


class _GuardObserver(Observer):
    """Keeps the crash guard told where the rows are and how far the run got."""

    def __init__(self) -> None:
        self.start = 0.0
        self.span = 0.0
        self.step = 0.0
        self.array_id = 0

    def run_started(self, start) -> None:
        self.start, self.step, self.span = start.start_time, start.step, start.n_steps * start.step
        crashguard.reached(start.start_time)

    def steps_done(self, fraction: float) -> None:
        crashguard.reached(self.start + fraction * self.span)

    def rows_recorded(self, record: np.ndarray, n_complete: int) -> None:
        if id(record) != self.array_id and record.flags.c_contiguous:  # the compiled loop's whole array, once
            self.array_id = id(record)
            crashguard.record(record.ctypes.data, record.nbytes)
        crashguard.reached(self.start + n_complete * self.step)


@dataclass
class Crash:
    """How an isolated child ended without finishing: `how` ("died of SIGSEGV", "exited with status 3 (exit()
    called inside an FMU)"), the instance(s) whose FMU binary was on the call stack ("" if none or unknown), the
    time the run had reached, and the rows complete at the crash (None: none could be recovered)."""
    how: str
    instance: str
    time: float | None
    partial: RunResult | None

    def message(self) -> str:
        where = f"instance {self.instance}" if self.instance else "the run (no FMU binary on the call stack)"
        when = f" after t = {self.time!r} s" if self.time is not None else ""
        return f"{where} crashed{when}: the process running it {self.how}"


def run_isolated(scenario: Scenario, work: Callable[[], int]) -> int | Crash:
    """work() in a forked child; its exit status, or the Crash that ended it. An exception work() raises is
    raised here (pickled across), so the caller's error handling is the same as without isolation."""
    guarded = crashguard.available()  # compiled here, before forking, not in every child
    sys.stdout.flush()
    sys.stderr.flush()
    relays = [_Relay(name) for name in ("stdout", "stderr") if not _has_fd(getattr(sys, name))]
    # The outcome comes through a pipe, not a file: a file size limit or a full disk must not lose it.
    outcome = _Relay("", collect=True)
    with tempfile.TemporaryFile() as report:
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child (coverage sees only the parent)
            for relay in relays:
                relay.in_child()
            os.close(outcome.read)
            _child(work, report.fileno(), outcome.write, guarded)
        for relay in (*relays, outcome):
            relay.in_parent()
        try:
            status = _wait(pid)
        finally:
            for relay in (*relays, outcome):
                relay.join()
        raised = _outcome(outcome.collected)
        if os.WIFEXITED(status) and raised is not None and not isinstance(raised, int):
            raise raised
        code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else None
        if code is not None and isinstance(raised, int):  # work() returned: the child's exit status
            return code
        return _crash(scenario, status, crashguard.read_report(report.fileno()))


def _has_fd(stream) -> bool:
    """Whether the stream writes to a file descriptor the child inherits (not e.g. a test's capture object)."""
    try:
        stream.fileno()
        return True
    except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is an OSError and a ValueError
        return False


class _Relay:
    """The child's sys.stdout or sys.stderr sent through a pipe to this process's, where that stream is a Python
    object of this process (a caller's capture) the child's writes would not reach."""

    def __init__(self, name: str, collect: bool = False):
        import threading  # noqa: PLC0415

        self.name, self.target = name, getattr(sys, name) if name else None
        self.collected = b""
        self.collect = collect  # keep the bytes (the child's outcome) instead of writing them to a stream
        self.read, self.write = os.pipe()
        self.thread = threading.Thread(target=self._pump, name=f"vsj-cosim-relay-{name}", daemon=True)

    def in_child(self) -> None:
        os.close(self.read)
        setattr(sys, self.name, io.TextIOWrapper(os.fdopen(self.write, "wb"), encoding="utf-8",
                                                 errors="replace", line_buffering=True))

    def in_parent(self) -> None:
        os.close(self.write)
        self.thread.start()

    def _pump(self) -> None:
        if self.collect:
            with os.fdopen(self.read, "rb") as pipe:
                self.collected = pipe.read()
            return
        import codecs  # noqa: PLC0415

        decode = codecs.getincrementaldecoder("utf-8")(errors="replace").decode  # a character may span two reads
        with os.fdopen(self.read, "rb") as pipe:
            for chunk in iter(lambda: pipe.read1(1 << 16), b""):
                self.target.write(decode(chunk))
        self.target.write(decode(b"", final=True))
        self.target.flush()

    def join(self) -> None:
        self.thread.join()


def _child(work: Callable[[], int], report_fd: int, outcome_fd: int, guarded: bool) -> None:
    """In the child: never returns (os._exit), whatever work() does."""
    code = 1
    try:
        os.setpgid(0, 0)  # Ctrl-C reaches the parent's group only: the parent passes it on once
        if sys.platform.startswith("linux"):
            ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if guarded and crashguard.arm(report_fd):
            _IN_CHILD.append(_GuardObserver())
            # a process this one forks (the plot helper) reports nothing: its exit is not the run's crash
            os.register_at_fork(after_in_child=crashguard.disarm)
            _watch_python_records()
        code = work()
        _send(outcome_fd, int(code))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
        _send(outcome_fd, code)
    except BaseException as exc:  # noqa: BLE001 - handed to the parent, which raises it as it would have
        _send(outcome_fd, exc)
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            crashguard.disarm()
            os._exit(code if isinstance(code, int) and 0 <= code < 256 else 1)


def _watch_python_records() -> None:
    """In the child only: the Python loop's record arrays (one per type, every row) are told to the crash guard
    as run_scenario lays them out. The observers never see them (the Python loop hands no rows over while it
    steps), so run.plan_layout is wrapped here, in this forked process alone."""
    from . import run as run_module  # noqa: PLC0415
    from ..fmi.types import STEPPED  # noqa: PLC0415

    original = getattr(run_module, "plan_layout", None)
    if original is None:  # laid out elsewhere: the crash is still reported, without the Python loop's rows
        return

    def plan_layout(scenario, order, every_row=True):
        lay = original(scenario, order, every_row)
        if every_row:
            for slot, t in enumerate(STEPPED, start=1):
                crashguard.record(lay.records[t].ctypes.data, lay.records[t].nbytes, slot)
        return lay
    run_module.plan_layout = plan_layout


def _send(fd: int, value) -> None:
    try:
        data = pickle.dumps(value)
    except Exception:  # noqa: BLE001 - an exception that cannot be pickled: its text
        data = pickle.dumps(RuntimeError(f"{type(value).__name__}: {value}"))
    with os.fdopen(fd, "wb") as pipe:  # closed after: the parent's reader sees the end
        pipe.write(data)


def _outcome(data: bytes):
    """What the child sent (its exit status or the exception work() raised); None if it sent nothing."""
    try:
        return pickle.loads(data) if data else None
    except Exception:  # noqa: BLE001 - cut off by the child's death
        return None


def _wait(pid: int) -> int:
    """waitpid, passing SIGINT on to the child (once per signal) while it runs."""
    def forward(_sig, _frame) -> None:
        try:
            os.kill(pid, signal.SIGINT)
        except ProcessLookupError:
            pass

    main = _on_main_thread()
    old = signal.signal(signal.SIGINT, forward) if main else None
    try:
        while True:
            try:
                return os.waitpid(pid, 0)[1]
            except InterruptedError:  # pragma: no cover - PEP 475 retries; kept for other interpreters
                continue
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def _on_main_thread() -> bool:
    import threading  # noqa: PLC0415

    return threading.current_thread() is threading.main_thread()


def _how(status: int) -> str:
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        return f"died of {name}"
    return f"exited with status {os.WEXITSTATUS(status)} without finishing (exit() called inside an FMU?)"


def _crash(scenario: Scenario, status: int, report: crashguard.Report | None) -> Crash:
    names = _instances_of(scenario, report.objects) if report is not None else []
    instance = " or ".join(f"'{n}'" for n in names) + (" (the same FMU)" if len(names) > 1 else "")
    partial = None
    if report is not None and report.record:
        partial = _rows(scenario, report.record)
    elif report is not None and any(report.regions[1:]):
        partial = _python_rows(scenario, report.regions[1:], report.time)
    time = None
    if partial is not None and len(partial.time):
        time = float(partial.time[-1])
    elif report is not None:
        time = report.time
    how = _how(status)
    if report is not None and report.signal == 0 and os.WIFEXITED(status):
        how = f"exited with status {os.WEXITSTATUS(status)}: exit() was called inside the FMU"
    elif report is not None and report.signal == 0:  # without glibc's on_exit: another exit handler then died
        how = f"exit() was called inside the FMU (then the process {how} in another library's exit handler)"
    crash = Crash(how, instance, time, partial)
    if partial is not None:
        partial.status, partial.error = "error", crash.message()
        partial.status_instance, partial.status_time = names[0] if len(names) == 1 else "", time
    return crash


def _instances_of(scenario: Scenario, objects: tuple[str, ...]) -> list[str]:
    """The instances whose FMU binary is the first of `objects` (the call stack's shared objects) to be one."""
    by_library: dict[str, list[str]] = {}
    for name, spec in scenario.system.instances.items():
        try:
            folder = fmus.unzipped(Path(spec.fmu))
        except OSError:
            continue
        for lib in folder.glob("binaries/*/*"):
            by_library.setdefault(os.path.realpath(lib), []).append(name)
    for obj in objects:
        names = by_library.get(os.path.realpath(obj))
        if names:
            return names
    return []


def _python_rows(scenario: Scenario, regions: tuple[bytes, ...], reached: float) -> RunResult | None:
    """The rows of the Python loop's per-type records up to the last one it reported done (it reports every 1 %
    of the steps, after writing that row)."""
    from ..fmi.types import STEPPED, STORAGE  # noqa: PLC0415
    from .layout import plan_layout  # noqa: PLC0415
    from .run import plan_order  # noqa: PLC0415

    order, _reason = plan_order(scenario)
    lay = plan_layout(scenario, order, every_row=False)  # the columns' places; row 0 only, nothing large
    n_rows = scenario.experiment.n_steps + 1
    rows = min(round((reached - scenario.experiment.start_time) / scenario.experiment.step) + 1, n_rows)
    records = {t: np.frombuffer(data, dtype=np.dtype(STORAGE[t][0])).reshape(n_rows, -1)
               for t, data in zip(STEPPED, regions) if data}
    columns = {ref: records[t][:rows, j] for ref, (t, j) in lay.column.items() if t in records}
    return _result(scenario, columns, rows)


def _rows(scenario: Scenario, data: bytes) -> RunResult | None:
    """The rows complete in the compiled loop's record array (vsj_cosim.master.step_compiled.rows_complete), as
    the run's partial result; String columns, which that array does not hold, are left out."""
    from .step_compiled import rows_complete  # noqa: PLC0415

    columns = numeric_record(scenario)
    width = len(columns)
    if not width or len(data) % (8 * width):
        return None
    record = np.frombuffer(data, dtype=np.float64).reshape(-1, width)
    rows = rows_complete(record)
    return _result(scenario, {ref: record[:rows, j] for j, ref in enumerate(columns)}, rows)


def _result(scenario: Scenario, columns: dict[str, np.ndarray], rows: int) -> RunResult | None:
    """The partial result of `rows` complete rows of the numeric columns (every row; record_interval applied here)."""
    if rows < 1 or not columns:
        return None
    keep = slice(0, rows, scenario.experiment.record_every)
    values = {}
    for ref, col in columns.items():
        inst, var = ref.split(".", 1)
        kind = base_type(scenario.system.variables[inst][var].type)
        col = col[keep]
        values[ref] = col.astype(bool) if kind == "Boolean" else \
            col.astype(np.float64) if kind in ("Real", "Float64", "Float32") else col.astype(np.int32)
    time = scenario.experiment.start_time + np.arange(rows)[keep] * scenario.experiment.step
    from .run import plan_order  # noqa: PLC0415

    order, reason = plan_order(scenario)
    return RunResult(time=time, values=values, units={ref: scenario.system.unit(ref) for ref in values},
                     algorithm=scenario.experiment.algorithm, order=order, order_reason=reason, steps=rows - 1,
                     status="error")
