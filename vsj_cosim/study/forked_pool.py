"""A process pool for evaluations that depend only on their point: `vsj-cosim fit`'s Jacobian columns and
`vsj-cosim freqresp`'s stepped-sine points.

    pool = EvaluationPool(problem, jobs)     # problem.evaluate(point, instances) -> picklable result
    results = pool.map(points)               # in the order of the points
    pool.close()

As a sweep (vsj_cosim.study.sweep) and a tuning pool (vsj_cosim.study.tune) do: forked workers (the Linux
default) are made at the first map, after the problem exists, and read it from their copy of the parent's
memory, so a task carries a token and the point, not the pickled problem (its scenario, about 45 kB);
where workers are spawned, each task carries the problem. Each worker keeps its FMU instances between
evaluations and resets them (vsj_cosim.study.sweep.WORKER_INSTANCES), ignores Ctrl-C (the parent decides)
and dies with its parent. jobs <= 1: the evaluations run in this process, on the pool's own kept instances.

DaskEvaluationPool does the same on a Dask cluster (`--scheduler ADDRESS`): the problem is scattered to
every worker once, each task carries only its point, and a Dask worker keeps its instances as a sweep's
(vsj_cosim.study.sweep_dask). Evaluations depend only on their point, so the results are the same.

A crash inside an FMU (SIGSEGV, abort) kills the worker running it and breaks a process pool (issue 25: the
whole search died, its results lost). Here a worker's death costs only the evaluations it took with it: the
pool is made again and the lost points run again together; if the pool breaks again they run one at a time
on a one-worker pool, so that a death is that point's own, and that point is returned as the problem's own
failed result (problem.failed(point, reason), the form an evaluation whose run raises takes), the others
as they ran. On Dask, distributed gives up on a task after its workers' deaths (KilledWorker): each such
point runs again alone, and a second death makes it failed the same way.

isolate = True runs even single points and jobs = 1 on a (one-worker) pool; by default a pool isolates when a
third-party FMU is in the problem's scenarios (vsj_cosim.master.isolated.foreign_instances), whose crash in
this process would end the command. It costs a task's round trip per single point (the worker keeps its
instances, as any pool worker does).
"""
from __future__ import annotations

import itertools
import multiprocessing
import os
import signal
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, Sequence

from ..fmi.instance_cache import InstanceCache
from ..master.isolated import wanted as isolation_wanted
from ..system.scenario import Scenario


class Evaluable(Protocol):
    def evaluate(self, point: Any, instances: InstanceCache | None = None) -> Any: ...

    def failed(self, point: Any, reason: str) -> Any:
        """The result of an evaluation at point that failed for reason (the worker running it died)."""
        ...


def isolate_for(problem: Any) -> bool:
    """Whether the problem's evaluations must run out of this process: a third-party FMU is in one of its
    scenarios (a problem holds them as `scenarios`, or its one as `scenario`)."""
    held = getattr(problem, "scenarios", None) or [getattr(problem, "scenario", None)]
    return any(isolation_wanted(sc, None) for sc in held if isinstance(sc, Scenario))


# The problems of this process's open pools, by token (read by forked workers from their copy).
_PROBLEMS: dict[int, Evaluable] = {}
_TOKENS = itertools.count()


def _worker_init(parent: int) -> None:
    from .sweep import _worker_init as sweep_worker_init  # noqa: PLC0415 - the one set-up of a worker process

    sweep_worker_init(parent)


def _evaluate_forked(token: int, point: Any) -> Any:
    from .sweep import WORKER_INSTANCES  # noqa: PLC0415

    return _PROBLEMS[token].evaluate(point, instances=WORKER_INSTANCES)


def _evaluate_spawned(problem: Evaluable, point: Any) -> Any:
    from .sweep import WORKER_INSTANCES  # noqa: PLC0415

    return problem.evaluate(point, instances=WORKER_INSTANCES)


def default_jobs() -> int:
    return os.cpu_count() or 1


class EvaluationPool:
    def __init__(self, problem: Evaluable, jobs: int | None = None, isolate: bool | None = None):
        self.problem = problem
        self.jobs = max(1, jobs if jobs is not None else default_jobs())
        self.isolate = isolate_for(problem) if isolate is None else isolate
        self.kept = InstanceCache()   # the in-process evaluations' instances (jobs = 1, and single points)
        self.token = next(_TOKENS)
        self._pool: ProcessPoolExecutor | None = None

    def evaluate(self, point: Any) -> Any:
        """One evaluation (e.g. the point a search moves to: nothing to run beside it): in this process unless
        isolated."""
        if self.isolate:
            return self.map([point])[0]
        return self.problem.evaluate(point, instances=self.kept)

    def map(self, points: Sequence[Any]) -> list[Any]:
        if not self.isolate and (self.jobs <= 1 or len(points) < 2):
            return [self.problem.evaluate(p, instances=self.kept) for p in points]
        _PROBLEMS[self.token] = self.problem  # before the first map forks the workers
        from .sweep import run_rounds  # noqa: PLC0415

        results: list[Any] = [None] * len(points)

        def one_round(pending: list[int], alone: bool) -> tuple[list[int], str]:
            if alone:
                pool = self._new_pool(1)
                lost, died = self._round(pool, points, pending, results)  # a broken pool is stopped there
                if not lost:
                    pool.shutdown()
                return lost, died
            if self._pool is None:
                self._pool = self._new_pool(self.jobs)
            lost, died = self._round(self._pool, points, pending, results)
            if lost:  # the broken pool was stopped there: the next round makes another
                self._pool = None
            return lost, died

        def died(i: int, reason: str) -> None:
            results[i] = self.problem.failed(points[i], reason)

        run_rounds(list(range(len(points))), one_round, died)
        return results

    def _new_pool(self, jobs: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init, initargs=(os.getpid(),))

    def _round(self, pool: ProcessPoolExecutor, points: Sequence[Any], indices: list[int],
               results: list[Any]) -> tuple[list[int], str]:
        """Run points[indices] on pool into results; returns the indices lost to a broken pool (in order) and,
        if a worker died of a signal, a message naming it. A broken or interrupted pool is stopped here."""
        from .sweep import _death_of, _stop  # noqa: PLC0415

        # SIGINT is held while the first map forks the workers (as in vsj_cosim.study.sweep.run_sweep: a
        # KeyboardInterrupt inside the fork's handlers would be lost).
        hold = hasattr(signal, "pthread_sigmask")
        if hold:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            futures: dict[Future, int] = {}
            workers: list = []
            try:
                for i in indices:
                    futures[self._submit(pool, points[i])] = i
                    # The workers (forked at the first submit) are taken at once: a broken pool forgets them,
                    # and the first point may kill its worker before the others are handed out.
                    workers = workers or list((getattr(pool, "_processes", None) or {}).values())
            except BrokenProcessPool:  # a worker died while the points were being handed out
                pass
        finally:
            if hold:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        handed = set(futures.values())
        lost = [i for i in indices if i not in handed]
        try:
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    results[i] = fut.result()
                except BrokenProcessPool:
                    lost.append(i)
                except Exception as exc:  # noqa: BLE001 - a result that could not be returned: this point's failure
                    results[i] = self.problem.failed(points[i], f"{type(exc).__name__}: {exc}")
        except BaseException:
            _stop(pool)
            if pool is self._pool:
                self._pool = None
            raise
        if not lost:
            return [], ""
        _stop(pool)
        return sorted(lost), _death_of(workers)

    def _submit(self, pool: ProcessPoolExecutor, point: Any) -> Future:
        if multiprocessing.get_start_method() == "fork":
            return pool.submit(_evaluate_forked, self.token, point)
        return pool.submit(_evaluate_spawned, self.problem, point)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        _PROBLEMS.pop(self.token, None)
        self.kept.clear()

    def __enter__(self) -> "EvaluationPool":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskEvaluationPool:
    """EvaluationPool's interface over a Dask cluster (an address, a Client or a cluster object)."""

    def __init__(self, problem: Evaluable, scheduler: Any):
        from .sweep_dask import _client  # noqa: PLC0415 - optional dependency

        self.problem = problem
        self.kept = InstanceCache()
        self.client, self.owned = _client(scheduler)
        self.remote = self.client.scatter(problem, broadcast=True)

    def evaluate(self, point: Any) -> Any:
        return self.problem.evaluate(point, instances=self.kept)

    def map(self, points: Sequence[Any]) -> list[Any]:
        if len(points) < 2:
            return [self.evaluate(p) for p in points]
        from distributed import KilledWorker, wait  # noqa: PLC0415

        from .sweep_dask import DASK_WORKER_DIED  # noqa: PLC0415

        def settle(fut, point: Any) -> Any:
            """The point's result; None if distributed gave up on it after its workers died."""
            try:
                return fut.result()
            except KilledWorker:
                return None
            except Exception as exc:  # noqa: BLE001 - the task raised (evaluate returns a run's own failure)
                return self.problem.failed(point, f"the Dask task failed: {type(exc).__name__}: {exc}")

        futures = self.client.map(_evaluate_spawned, [self.remote] * len(points), list(points), pure=False)
        wait(futures)
        results = [settle(f, p) for f, p in zip(futures, points)]
        # A dying worker takes the tasks it held with it, the innocent ones too: each runs again alone, so that a
        # death then is its own (as vsj_cosim.study.sweep_dask does for a sweep's combinations).
        for i, point in enumerate(points):
            if results[i] is None:
                again = self.client.submit(_evaluate_spawned, self.remote, point, pure=False)
                wait([again])
                results[i] = settle(again, point)
                if results[i] is None:
                    results[i] = self.problem.failed(point, DASK_WORKER_DIED)
        return results

    def close(self) -> None:
        if self.owned:
            self.client.close()
        self.kept.clear()

    def __enter__(self) -> "DaskEvaluationPool":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_pool(problem: Evaluable, jobs: int | None = None, scheduler: Any = None,
              isolate: bool | None = None) -> EvaluationPool | DaskEvaluationPool:
    """A Dask pool when a scheduler is given, else the local process pool (isolate: see the module docstring)."""
    return DaskEvaluationPool(problem, scheduler) if scheduler else EvaluationPool(problem, jobs, isolate)
