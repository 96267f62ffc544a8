"""Running a scenario's sweep combinations in parallel over the machine's cores.

The workers are forked once per sweep and each runs many combinations: its FMU libraries, the
compiled loop and the CSV formatter stay loaded from one combination to the next (vsj_cosim.fmi.slaves
keeps each library open for the process). A combination's record is the bulk of what a worker would
send back (200 001 rows x 11 columns = 18 MB for a 20 s run at 0.1 ms), so a caller that only needs
a summary passes `finish`: the worker calls finish(index, label, scenario, result, error) itself,
e.g. to write the combination's files into its sub-folder, and sends back only what finish returns.
The serial path (jobs=1) calls the same finish in-process, so both write the same files.

Tasks: forked workers (the default on Linux) hold a copy of the parent's memory as it was when they
were forked, which is after the combinations exist, so a task carries only the sweep's token and the
combination's index and the worker reads the Scenario, the engine and finish from its copy of `_SWEEPS`
(pickling a Scenario there and back cost about 0.9 ms a combination). Where workers are spawned
instead (macOS, Windows, a forkserver default), the task carries the Scenario as before.

Instances: a worker keeps the FMU instances of a combination that ran to its end and resets them
(fmi2Reset / fmi3Reset) for its next combination instead of instantiating afresh
(vsj_cosim.fmi.instance_cache; same instance name and FMU file only). The results are the same bit
for bit (tests/study/test_instance_reuse.py); experiment.reuse_instances = false, or `vsj-cosim run
--fresh-instances`, instantiates every combination afresh, for FMUs whose reset cannot be trusted.

Signals (docs/reliability.md): the workers ignore SIGINT (Ctrl-C reaches the whole process group; the
parent decides) and die with their parent (prctl PR_SET_PDEATHSIG on Linux, and a thread watching the
parent's pid everywhere). Ctrl-C in the parent stops the sweep: queued combinations are cancelled, running
ones killed, and SweepInterrupted carries what had finished.
"""
from __future__ import annotations

import ctypes
import itertools
import multiprocessing
import multiprocessing.util
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, NamedTuple

from ..errors import SimulationError
from ..fmi.instance_cache import InstanceCache
from ..master.run import Interrupted, Result, run_scenario
from ..system.scenario import Scenario
from . import record_handover

Finish = Callable[[int, str, Scenario, "Result | None", str], Any]


class Outcome(NamedTuple):
    """One combination of a sweep: its label, its result (finish(...)'s value when a finish was given; None if
    it failed before its first sample) and the error that ended it ("" if none)."""
    label: str
    result: Any
    error: str


PR_SET_PDEATHSIG = 1  # linux/prctl.h
PARENT_POLL = 0.5     # s between the watchdog's looks at the parent pid
WORKER_DIED = "the worker process running it died (killed, or out of memory)"

# The instances a worker process keeps between its combinations (a pool worker's, a Dask worker's).
WORKER_INSTANCES = InstanceCache()

# The running pool sweeps of this process by token: (combinations, engine, finish, the path stem of its
# records' files in /dev/shm). A forked worker reads its sweep's from its copy; the parent drops the entry
# when the sweep ends.
_SWEEPS: dict[int, tuple[list[tuple[str, Scenario]], str, "Finish | None", str]] = {}
_TOKENS = itertools.count()


class SweepInterrupted(Exception):
    """Ctrl-C stopped the sweep. `partial`: per combination (label, result, error) for those that finished,
    None for those that did not run to the end."""

    def __init__(self, partial: list):
        super().__init__("sweep interrupted")
        self.partial = partial


def _worker_init(parent: int) -> None:
    """In each worker: ignore Ctrl-C, and exit as soon as the parent is gone (a worker blocked on its task
    queue would otherwise wait forever)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="vsj-cosim-parent-watch", daemon=True).start()
    # A worker told to exit frees its kept instances (an FMU may hold files or memory outside the process).
    multiprocessing.util.Finalize(WORKER_INSTANCES, WORKER_INSTANCES.clear, exitpriority=10)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what is queued and kill what runs (shutdown alone would wait for every running combination)."""
    processes = list(getattr(pool, "_processes", {}).values())  # the executor keeps no public handle on them
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        try:
            proc.kill()
        except (OSError, ValueError):
            pass
    for proc in processes:
        proc.join(5)


def run_combination(scenario: Scenario, engine: str = "c",
                    instances: InstanceCache | None = None) -> tuple[Result | None, str]:
    """(result, "") or (partial result or None, error message): exceptions do not cross processes intact.
    The worker of both the local pool and the Dask tasks (vsj_cosim.study.sweep_dask.run_one). instances:
    the worker's kept instances, used unless the scenario says experiment.reuse_instances = false."""
    try:
        return run_scenario(scenario, log=lambda _msg: None, engine=engine,
                            instances=instances if scenario.options.reuse_instances else None), ""
    except Interrupted:  # Ctrl-C in a serial sweep: the sweep stops, not just this combination
        raise KeyboardInterrupt from None
    except SimulationError as exc:
        return exc.partial, str(exc)


def _task(index: int, label: str, scenario: Scenario, engine: str, finish: Finish | None,
          instances: InstanceCache | None = None) -> tuple[Any, str]:
    """One combination, run and finished (its files written); any failure of either is this combination's
    error, never the sweep's: a full disk, a writer's error or an overflow cost only this combination."""
    try:
        result, error = run_combination(scenario, engine, instances if instances is not None else WORKER_INSTANCES)
        return (finish(index, label, scenario, result, error) if finish is not None else result), error
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - recorded as this combination's failure, with its reason
        return None, f"{type(exc).__name__}: {exc}"


def _forked_task(token: int, index: int) -> tuple[Any, str]:
    """A forked worker's task: the combination, engine and finish from the parent's memory at the fork. A
    whole record goes back through a file (vsj_cosim.study.record_handover), not the pipe."""
    combos, engine, finish, path_stem = _SWEEPS[token]
    label, scenario = combos[index]
    res, err = _task(index, label, scenario, engine, finish)
    if finish is None and isinstance(res, Result):
        res = record_handover.ship(res, path_stem)
    return res, err


def _submit(pool: ProcessPoolExecutor, combos: list[tuple[str, Scenario]], indices: list[int], engine: str,
            finish: Finish | None, token: int) -> dict:
    if multiprocessing.get_start_method() == "fork":
        return {pool.submit(_forked_task, token, i): i for i in indices}
    return {pool.submit(_task, i, combos[i][0], combos[i][1], engine, finish): i for i in indices}


def _pool_round(combos, indices: list[int], jobs: int, engine: str, finish: Finish | None, token: int,
                record: Callable[[int, Any, str], None]) -> tuple[list[int], str]:
    """Run the combinations `indices` on a pool of `jobs` workers, recording each that ends; returns those lost
    to a broken pool (in order) and, if a worker died of a signal, a message naming it."""
    pool = ProcessPoolExecutor(max_workers=max(1, min(jobs, len(indices))), initializer=_worker_init,
                               initargs=(os.getpid(),))
    lost: list[int] = []
    try:
        # SIGINT is held while the first submit forks the workers: a KeyboardInterrupt raised inside the
        # fork's at-fork handlers is only printed ("Exception ignored in ... _releaseLock") and the sweep
        # would run to its end. Unblocked, a pending SIGINT is raised here, where it stops the sweep.
        hold = hasattr(signal, "pthread_sigmask")
        if hold:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            futures = _submit(pool, combos, indices, engine, finish, token)
        finally:
            if hold:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        workers = list(getattr(pool, "_processes", {}).values())  # a broken pool forgets them
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                res, err = fut.result()
                if isinstance(res, record_handover.Shipped):
                    res = record_handover.land(res)
            except BrokenProcessPool:
                lost.append(i)
                continue
            except Exception as exc:  # noqa: BLE001 - a result that cannot be returned: this combination's
                res, err = None, f"{type(exc).__name__}: {exc}"
            record(i, res, err)
    except BaseException:
        _stop(pool)
        raise
    if not lost:
        pool.shutdown()
        return [], ""
    _stop(pool)
    return sorted(lost), _death_of(workers)


def run_rounds(pending: list[int], one_round: Callable[[list[int], bool], tuple[list[int], str]],
               died: Callable[[int, str], None]) -> None:
    """Run the tasks `pending` in rounds of one_round(indices, alone) -> (the indices lost to a broken pool, in
    order; how its worker died): the lost ones again together, and those a second pool also loses one at a time
    on a one-worker pool (alone), where the lowest lost is the one that broke it: died(index, reason) for it,
    the rest go on. The local sweep's and the searches' pools (vsj_cosim.study.forked_pool) both run so."""
    alone = False
    while pending:
        lost, how = one_round(pending, alone)
        if alone and lost:
            culprit = min(lost)
            died(culprit, how or WORKER_DIED)
            lost.remove(culprit)
        pending, alone = lost, bool(lost) and not alone


def _death_of(workers: list) -> str:
    """How the worker of a broken pool died, where a signal ended it: a crash's signal (SIGSEGV: a crash inside
    an FMU) before the SIGTERM/SIGKILL with which the pool ends the others."""
    signals = []
    for proc in workers:
        proc.join(5)
        # The pool's manager thread may be reaping it at the same moment: our waitpid then fails (ECHILD) and the
        # exit code appears only once that thread has stored it.
        deadline = time.monotonic() + 2.0
        while proc.exitcode is None and time.monotonic() < deadline:
            time.sleep(0.005)
        if proc.exitcode is not None and proc.exitcode < 0:
            signals.append(-proc.exitcode)
    if not signals:  # the pool may have reaped it another way: its signal is then not known here
        return ""
    sig = min(signals, key=lambda n: n in (signal.SIGTERM, signal.SIGKILL))
    try:
        name = signal.Signals(sig).name
    except ValueError:
        name = f"signal {sig}"
    cause = "a kill" if sig in (signal.SIGTERM, signal.SIGKILL) else "a crash inside an FMU"
    return f"the worker process running it died of {name} ({cause})"


def run_sweep(combos: list[tuple[str, Scenario]], jobs: int | None = None,
              progress: Callable[[int, int, str], None] | None = None, engine: str = "c",
              finish: Finish | None = None) -> list[Outcome]:
    """Run every (label, scenario); returns (label, result, error) in the input order, where result is
    finish(...)'s value when finish is given (it must be picklable: a module-level function or a
    functools.partial of one)."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(combos)))
    out: list[Outcome | None] = [None] * len(combos)
    if jobs == 1:
        kept = InstanceCache()  # this sweep's: freed at its end, whatever the process does next
        try:
            for i, (label, sc) in enumerate(combos):
                res, err = _task(i, label, sc, engine, finish, kept)
                out[i] = Outcome(label, res, err)
                if progress:
                    progress(i + 1, len(combos), label)
        except KeyboardInterrupt:
            raise SweepInterrupted(out) from None
        finally:
            kept.clear()
        return out  # type: ignore[return-value]
    token = next(_TOKENS)
    path_stem = record_handover.stem(token)
    _SWEEPS[token] = (combos, engine, finish, path_stem)  # before the first submit forks the workers
    done = [0]

    def record(i: int, res: Any, err: str) -> None:
        out[i] = Outcome(combos[i][0], res, err)
        done[0] += 1
        if progress:
            progress(done[0], len(combos), combos[i][0])

    try:
        # A worker that dies (a crash inside an FMU, a kill) breaks the whole pool: every combination still
        # running or queued then fails with BrokenProcessPool. Those are run again; the ones a second pool
        # also loses are run one at a time, where the one that breaks the pool is the one running (the lowest
        # index left: one worker takes them in order). Only that one is recorded as died.
        run_rounds(list(range(len(combos))),
                   lambda pending, alone: _pool_round(combos, pending, 1 if alone else jobs, engine, finish, token,
                                                      record),
                   lambda culprit, died: record(culprit, None, died))
    except KeyboardInterrupt:
        raise SweepInterrupted(out) from None
    finally:
        _SWEEPS.pop(token, None)
        record_handover.remove_leftovers(path_stem)
    return out  # type: ignore[return-value]
