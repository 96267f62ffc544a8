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
"""
from __future__ import annotations

import itertools
import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Protocol, Sequence

from ..fmi.instance_cache import InstanceCache


class Evaluable(Protocol):
    def evaluate(self, point: Any, instances: InstanceCache | None = None) -> Any: ...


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
    def __init__(self, problem: Evaluable, jobs: int | None = None):
        self.problem = problem
        self.jobs = max(1, jobs if jobs is not None else default_jobs())
        self.kept = InstanceCache()   # the in-process evaluations' instances (jobs = 1, and single points)
        self.token = next(_TOKENS)
        self._pool: ProcessPoolExecutor | None = None

    def evaluate(self, point: Any) -> Any:
        """One evaluation in this process (e.g. the point a search moves to: nothing to run beside it)."""
        return self.problem.evaluate(point, instances=self.kept)

    def map(self, points: Sequence[Any]) -> list[Any]:
        if self.jobs <= 1 or len(points) < 2:
            return [self.evaluate(p) for p in points]
        if self._pool is None:
            _PROBLEMS[self.token] = self.problem  # before the first map forks the workers
            self._pool = ProcessPoolExecutor(max_workers=self.jobs, initializer=_worker_init,
                                             initargs=(os.getpid(),))
        # SIGINT is held while the first map forks the workers (as in vsj_cosim.study.sweep.run_sweep: a
        # KeyboardInterrupt inside the fork's handlers would be lost).
        hold = hasattr(signal, "pthread_sigmask")
        if hold:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            if multiprocessing.get_start_method() == "fork":
                futures = [self._pool.submit(_evaluate_forked, self.token, p) for p in points]
            else:
                futures = [self._pool.submit(_evaluate_spawned, self.problem, p) for p in points]
        finally:
            if hold:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        return [f.result() for f in futures]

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
        futures = self.client.map(_evaluate_spawned, [self.remote] * len(points), list(points), pure=False)
        return self.client.gather(futures)

    def close(self) -> None:
        if self.owned:
            self.client.close()
        self.kept.clear()

    def __enter__(self) -> "DaskEvaluationPool":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_pool(problem: Evaluable, jobs: int | None = None, scheduler: Any = None) -> EvaluationPool | DaskEvaluationPool:
    """A Dask pool when a scheduler is given, else the local process pool."""
    return DaskEvaluationPool(problem, scheduler) if scheduler else EvaluationPool(problem, jobs)
