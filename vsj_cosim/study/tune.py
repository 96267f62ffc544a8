"""Tuning by co-simulation: scipy.optimize over a Problem (vsj_cosim.study.tune_eval), every evaluation
one in-process master run per scenario.

    tuner = Tuner(problem, Settings(method="local", max_evals=200))
    outcome = tuner.run()            # outcome.best, outcome.history (every Evaluation, in order)

Search space: each varied parameter is mapped to [0, 1] (linearly, or on log(x) for LO:HI:log), so the
optimizers see the unit cube whatever the parameters' scales.

Score (what the optimizer minimizes): the objective plus, for constraints, a penalty
    score = objective + penalty * |objective(start)| * sum(relative violations)
(relative violation: how far beyond the bound, divided by |bound|; vsj_cosim.study.tune_spec.Constraint);
a failed evaluation scores +inf. The reported best is the feasible evaluation of lowest objective (the
penalty only steers the search); when no evaluation is feasible, the one of lowest score, flagged.

Methods:
- local: Nelder-Mead with bounds (scipy), initial simplex the start point plus 0.15 along each unit axis
  (towards the inside), restarted from the best point with a simplex half as large while the budget
  lasts and a restart still improves the score by more than `ftol` (relative);
- powell: Powell's method with bounds (scipy), restarted the same way;
- global: differential_evolution (scipy, seeded by --seed, the start point in the initial population,
  updating="deferred": a whole generation is evaluated as one batch, on a process pool over the
  machine's cores or on a Dask cluster, with the same result as one process) for 75 % of the budget
  (global_share), then the local method from its best point for the rest (a derivative-free polish:
  scipy's own polish needs gradients, which a friction-limited loop does not have).

The budget max_evals counts simulations of distinct points (the start point included); a point seen
before is not run again. Everything is deterministic: the same command gives the same history.
"""
from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..fmi.instance_cache import InstanceCache
from .forked_pool import DaskEvaluationPool, EvaluationPool
from .tune_eval import CaseRun, Evaluation, Problem

METHODS = ("local", "powell", "global")


@dataclass
class Settings:
    method: str = "local"
    max_evals: int = 200
    seed: int = 0
    penalty: float = 10.0
    ftol: float = 1e-4        # relative: local methods stop when the score changes less than this
    xtol: float = 1e-4        # on the unit cube
    popsize: int = 8          # global: population = popsize * number of parameters
    global_share: float = 0.75  # global: share of the budget for differential evolution; the rest polishes
    jobs: int | None = None   # global: worker processes (default: all cores)
    scheduler: str | None = None  # global: Dask scheduler address instead of local processes
    start: list[float] | None = None


class BudgetExhausted(Exception):
    pass


@dataclass
class Outcome:
    history: list[Evaluation]
    scores: list[float]
    best: int                     # index into history
    start: int = 0
    feasible: bool = True
    stopped: str = ""             # why the search ended
    wall_time: float = 0.0
    objective_scale: float = 1.0  # |objective(start)|, the penalty's scale

    @property
    def best_evaluation(self) -> Evaluation:
        return self.history[self.best]


@dataclass
class Tuner:
    problem: Problem
    settings: Settings
    progress: Callable[[int, int, float, float], None] | None = None  # (evals, budget, best, elapsed)
    history: list[Evaluation] = field(default_factory=list)
    scores: list[float] = field(default_factory=list)
    _seen: dict[tuple[float, ...], int] = field(default_factory=dict)
    _scale: float = 1.0
    _started: float = 0.0
    _mapper: EvaluationPool | DaskEvaluationPool | None = None   # a batch's points over workers
    _case_pool: "_CasePool | None" = None   # robust: one point's cases over worker processes
    _exact: dict[tuple[float, ...], list[float]] = field(default_factory=dict)
    # One point at a time: in this process on its kept instances, or, with a third-party FMU (whose crash
    # would end the command), on a one-worker pool (vsj_cosim.study.forked_pool).
    _single: EvaluationPool | None = None

    # ------------------------------------------------------------------ evaluation and bookkeeping

    def _x(self, u) -> list[float]:
        # The start point is evaluated at its exact values, not at their round trip through the unit cube.
        exact = self._exact.get(tuple(float(v) for v in u))
        return list(exact) if exact is not None else [p.from_unit(v) for p, v in zip(self.problem.params, u)]

    def _score(self, ev: Evaluation) -> float:
        if ev.failed:
            return math.inf
        return ev.objective + self.settings.penalty * self._scale * ev.violation

    def evaluate_batch(self, us) -> list[float]:
        """Scores of the points (unit-cube coordinates); new points are simulated and recorded."""
        xs = [tuple(self._x(u)) for u in us]
        new = [x for x in dict.fromkeys(xs) if x not in self._seen]
        room = self.settings.max_evals - len(self.history)
        todo = new[:max(room, 0)]
        for x, ev in zip(todo, self._run(todo)):
            self._seen[x] = len(self.history)
            self.history.append(ev)
            self.scores.append(self._score(ev))
            if self.progress:
                self.progress(len(self.history), self.settings.max_evals, self._best_objective(),
                              time.perf_counter() - self._started)
        if len(todo) < len(new):
            raise BudgetExhausted
        return [self.scores[self._seen[x]] for x in xs]

    def _run(self, xs: list[tuple[float, ...]]) -> list[Evaluation]:
        if self._mapper is not None and len(xs) >= 2:
            return self._mapper.map([list(x) for x in xs])
        jobs = self._jobs()
        if len(self.problem.cases) > 1 and jobs > 1 and not self.settings.scheduler:
            # a robust search that evaluates one point at a time (local, powell, the global polish): its cases
            # run in parallel instead
            if self._case_pool is None:
                self._case_pool = _CasePool(self.problem, min(jobs, len(self.problem.cases)))
            return [self._case_pool.evaluate(list(x)) for x in xs]
        if self._single is None:
            self._single = EvaluationPool(self.problem, 1)
        return [self._single.evaluate(list(x)) for x in xs]

    def _jobs(self) -> int:
        if self.settings.jobs is not None:
            return self.settings.jobs
        import os  # noqa: PLC0415
        return os.cpu_count() or 1

    def score(self, u) -> float:
        return self.evaluate_batch([u])[0]

    def _best_objective(self) -> float:
        feas = [ev.objective for ev in self.history if ev.feasible]
        return min(feas) if feas else float("nan")

    def best_index(self) -> tuple[int, bool]:
        feas = [i for i, ev in enumerate(self.history) if ev.feasible]
        if feas:
            return min(feas, key=lambda i: (self.history[i].objective, i)), True
        return min(range(len(self.history)), key=lambda i: (self.scores[i], i)), False

    # ------------------------------------------------------------------------------- the search

    def run(self) -> Outcome:
        self._started = time.perf_counter()
        x0 = self.settings.start or self.problem.start_point()
        x0 = [min(p.hi, max(p.lo, float(x))) for p, x in zip(self.problem.params, x0)]
        u0 = np.array([min(1.0, max(0.0, p.to_unit(x))) for p, x in zip(self.problem.params, x0)])
        self._exact[tuple(float(v) for v in u0)] = x0
        stopped = "converged"
        try:
            self.score(u0)
            start = self.history[0]
            self._scale = abs(start.objective) if not start.failed and start.objective != 0 else 1.0
            self.scores[0] = self._score(start)
            if self.settings.method == "global":
                self._global(u0)
            else:
                self._local(u0)
        except BudgetExhausted:
            stopped = f"budget of {self.settings.max_evals} evaluations used"
        except KeyboardInterrupt:
            if not self.history:
                raise
            stopped = "interrupted"  # what was evaluated is kept and written
        finally:
            self._close()
            if self._single is not None:
                self._single.close()
                self._single = None
        best, feasible = self.best_index()
        return Outcome(self.history, self.scores, best, 0, feasible, stopped, time.perf_counter() - self._started,
                       self._scale)

    def _local(self, u0: np.ndarray) -> None:
        from scipy.optimize import minimize  # noqa: PLC0415 - scipy loads only when tuning

        n = len(u0)
        size, u = 0.15, u0
        bounds = [(0.0, 1.0)] * n
        previous = self.score(u)
        while True:
            left = self.settings.max_evals - len(self.history)
            if left <= 0:
                raise BudgetExhausted
            if self.settings.method == "powell":
                direc = np.eye(n) * size
                minimize(self.score, u, method="Powell", bounds=bounds,
                         options={"maxfev": left + 1, "xtol": self.settings.xtol, "ftol": self.settings.ftol,
                                  "direc": direc})
            else:
                simplex = np.array([u] + [u + size * e * (1.0 if u[i] + size <= 1.0 else -1.0)
                                          for i, e in enumerate(np.eye(n))])
                fatol = self.settings.ftol * self._scale
                minimize(self.score, u, method="Nelder-Mead", bounds=bounds,
                         options={"maxfev": left + n + 1, "xatol": self.settings.xtol, "fatol": fatol,
                                  "initial_simplex": np.clip(simplex, 0.0, 1.0)})
            best, _f = self.best_index()
            u = np.array([p.to_unit(self.history[best].params[p.key]) for p in self.problem.params])
            current = self.scores[best]
            if not previous - current > self.settings.ftol * max(abs(current), self._scale * 1e-12):
                return
            previous, size = current, size / 2

    def _global(self, u0: np.ndarray) -> None:
        from scipy.optimize import differential_evolution  # noqa: PLC0415

        n = len(u0)
        per_generation = self.settings.popsize * n
        share = self.settings.global_share * (self.settings.max_evals - 1)
        maxiter = max(1, math.floor(share / per_generation) - 1)  # the initial population is one generation
        self._mapper = self._make_mapper()
        rng = {"rng": self.settings.seed} if "rng" in inspect.signature(differential_evolution).parameters \
            else {"seed": self.settings.seed}
        differential_evolution(lambda u: self.score(u), [(0.0, 1.0)] * n, maxiter=maxiter,
                               popsize=self.settings.popsize, tol=self.settings.ftol, **rng,
                               workers=lambda _func, us: self.evaluate_batch(list(us)), updating="deferred",
                               polish=False, x0=u0, init="latinhypercube")
        self._close()
        best, _feasible = self.best_index()
        self._local(np.array([p.to_unit(self.history[best].params[p.key]) for p in self.problem.params]))

    # ---------------------------------------------------------------------- parallel evaluation

    def _make_mapper(self) -> EvaluationPool | DaskEvaluationPool | None:
        if self.settings.scheduler:
            return DaskEvaluationPool(self.problem, self.settings.scheduler)
        jobs = self._jobs()
        if jobs <= 1:
            return None
        return EvaluationPool(self.problem, jobs)

    def _close(self) -> None:
        if self._mapper is not None:
            self._mapper.close()
            self._mapper = None
        if self._case_pool is not None:
            self._case_pool.close()
            self._case_pool = None


class _Cases:
    """A robust problem's cases as the pool's points: point (x, k) is case k at x (a worker's death while running
    it fails that case, and so the evaluation, as a case whose run raises does)."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.scenarios = problem.scenarios  # what forked_pool reads to tell whether to isolate

    def evaluate(self, point: tuple[list[float], int], instances: InstanceCache | None = None) -> CaseRun:
        return self.problem.run_case(point[0], point[1], instances)

    def failed(self, point: tuple[list[float], int], reason: str) -> CaseRun:
        return {}, 0, [reason]


class _CasePool:
    """The cases of one point over worker processes (robust tuning with a method that evaluates one point at
    a time); the evaluation is combined here from the cases' runs, in the cases' order, so it is the one a
    single process computes."""

    def __init__(self, problem: Problem, jobs: int):
        self.problem = problem
        self.pool = EvaluationPool(_Cases(problem), jobs)

    def evaluate(self, x: list[float]) -> Evaluation:
        started = time.perf_counter()
        runs = self.pool.map([(x, k) for k in range(len(self.problem.cases))])
        return self.problem.combine_cases(x, runs, time.perf_counter() - started)

    def close(self) -> None:
        self.pool.close()
