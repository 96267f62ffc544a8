"""Fitting a scenario's parameters to a recording by co-simulation (`vsj-cosim fit`): weighted nonlinear
least squares (scipy.optimize.least_squares, trust-region reflective, bounds).

    problem = FitProblem(scenario, params, matches, recording)
    fit = Fitter(problem, jobs=2).run()     # fit.values, fit.stderr, fit.correlation, ...

Residuals: for every matched column j and recorded time t_i, r_ij = w_j (y_j(t_i) - d_j(t_i)), with y the
simulated variable (read at the run's row of t_i when the recording lies on the communication grid, else
interpolated linearly onto t_i) and w_j = 1 / sigma_j, sigma_j the column's noise scale (given, or estimated
from the recording: vsj_cosim.study.recording.noise_scale).

Search space: each parameter mapped onto [0, 1], linearly or on log(x) (vsj_cosim.study.tune_spec.Param),
so least_squares sees the unit cube whatever the parameters' scales. The Jacobian is by forward differences
in those coordinates (a step of `diff_step`, backwards at the upper bound), its columns simulated in
parallel on a process pool (vsj_cosim.study.forked_pool); the point itself is simulated once, in this
process. Every simulation reuses the previous one's FMU instances (fmi2Reset).

Statistics at the solution u* (m residuals, n parameters): s^2 = sum r^2 / (m - n) (about 1 when the
weights are the true noise levels), cov_u = s^2 (J^T J)^-1 (pseudo-inverse from the SVD), and in the
parameters' own units by the chain rule, cov_x = D cov_u D with D = diag(dx/du) (hi - lo, linear;
x ln(hi/lo), log). The 95 % interval is t(0.975, m - n) standard errors either side in the search coordinate:
symmetric for a linear parameter, geometric (x exp(+-t se_ln x)) for a log one. Warnings: a singular value of
J below sqrt(machine epsilon) times the largest (the data cannot separate the parameters of that direction),
and every pair with |correlation| > 0.95.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import SimulationError
from ..fmi.instance_cache import InstanceCache
from ..master.run import run_scenario
from ..system.scenario import Scenario
from .forked_pool import make_pool
from .recording import Grid, Recording, place_on_grid
from .tune_spec import Param

CORRELATION_WARNING = 0.95
DIFF_STEP = 1e-3   # forward-difference step on the unit cube (0.1 % of a linear range, 0.1 % of its decades)


@dataclass(frozen=True)
class Match:
    """A simulated variable `key` (inst.var) compared with the recording's `column`, noise scale `sigma`."""
    key: str
    column: str
    sigma: float
    sigma_source: str   # "given" (--noise) or "estimated" (from the recording)


@dataclass
class Residuals:
    """One simulation's residuals (weighted, concatenated over the matches) or the reason it failed."""
    values: np.ndarray | None
    seconds: float = 0.0
    error: str = ""


@dataclass
class FitProblem:
    """Plain data (pickles to spawned workers): the scenario to run (inputs driven, record = the matched
    variables), what is estimated, what is compared with what."""
    scenario: Scenario
    params: list[Param]
    matches: list[Match]
    recording: Recording
    engine: str = "c"
    grid: Grid = field(init=False)

    def __post_init__(self) -> None:
        self.grid = place_on_grid(self.recording, self.scenario)
        self.scenario = self.scenario.with_experiment(record=list(dict.fromkeys(m.key for m in self.matches)),
                                                      record_interval=None)
        self.data = np.concatenate([self.recording.columns[m.column] for m in self.matches])
        self.weights = np.concatenate([np.full(self.recording.time.size, 1.0 / m.sigma) for m in self.matches])

    @property
    def size(self) -> int:
        return int(self.data.size)

    def x_of(self, u) -> list[float]:
        return [p.from_unit(v) for p, v in zip(self.params, u)]

    def scenario_at(self, x: list[float]) -> Scenario:
        sc = self.scenario.with_system(instances={n: dataclasses.replace(s, parameters=dict(s.parameters))
                                                  for n, s in self.scenario.system.instances.items()})
        for p, v in zip(self.params, x):
            sc.system.instances[p.inst].parameters[p.var] = float(v)
        return sc

    def simulate(self, x: list[float], instances: InstanceCache | None = None) -> np.ndarray:
        """The matched variables at the recorded times, concatenated like `data`. Raises SimulationError."""
        sc = self.scenario_at(x)
        result = run_scenario(sc, log=lambda _msg: None, engine=self.engine,
                              instances=instances if sc.options.reuse_instances else None)
        if not result.complete:
            raise SimulationError(f"the run ended early ({result.status}) at t = {result.status_time}")
        parts = []
        for m in self.matches:
            y = np.asarray(result.values[m.key], dtype=np.float64)
            parts.append(y[self.grid.rows] if self.grid.rows is not None else
                         np.interp(self.recording.time, result.time, y))
        return np.concatenate(parts)

    def evaluate(self, u, instances: InstanceCache | None = None) -> Residuals:
        """Weighted residuals at the unit-cube point u (the pool's task)."""
        started = time.perf_counter()
        try:
            y = self.simulate(self.x_of(u), instances)
        except SimulationError as exc:
            return Residuals(None, time.perf_counter() - started, str(exc))
        except Exception as exc:  # an FMU that refuses the values at instantiation
            return Residuals(None, time.perf_counter() - started, f"{type(exc).__name__}: {exc}")
        return Residuals((y - self.data) * self.weights, time.perf_counter() - started)

    def failed(self, u, reason: str) -> Residuals:
        """The result at u when its worker process died running it (vsj_cosim.study.forked_pool): a failed run."""
        return Residuals(None, 0.0, reason)


@dataclass
class FitResult:
    params: list[Param]
    values: list[float]
    stderr: list[float]
    ci95: list[tuple[float, float]]
    correlation: np.ndarray
    residuals: np.ndarray            # weighted, at the solution
    start: list[float]
    start_cost: float                # 0.5 sum r^2 at the start
    cost: float                      # 0.5 sum r^2 at the solution
    residual_variance: float         # s^2 = sum r^2 / (m - n)
    singular_values: list[float]
    warnings: list[str]
    evaluations: int
    jacobians: int
    failed: int
    message: str
    wall_time: float
    dof: int

    def as_dict(self) -> dict[str, float]:
        return {p.key: v for p, v in zip(self.params, self.values)}


class FitFailed(Exception):
    pass


@dataclass
class Fitter:
    problem: FitProblem
    jobs: int | None = None
    scheduler: object = None         # a Dask scheduler address (or Client): the Jacobian's runs go there
    diff_step: float = DIFF_STEP
    max_evals: int = 400
    start: list[float] | None = None
    progress: Callable[[int, float], None] | None = None   # (simulations so far, cost of the latest)
    evaluations: int = 0
    failed: int = 0
    jacobians: int = 0
    _cache: dict = field(default_factory=dict)
    _penalty: np.ndarray | None = None

    def _residuals(self, u: np.ndarray) -> np.ndarray:
        key = tuple(float(v) for v in u)
        if key not in self._cache:
            self._record(key, self._pool.evaluate(list(key)))
        return self._cache[key]

    def _record(self, key: tuple[float, ...], res: Residuals) -> None:
        self.evaluations += 1
        if res.values is None or not np.all(np.isfinite(res.values)):
            # A failed run must not be accepted: residuals far above the start's make the step rejected and
            # the trust region shrink.
            self.failed += 1
            if self._penalty is None:
                raise FitFailed(res.error or "the simulation gave non-finite values")
            self._cache[key] = self._penalty
        else:
            self._cache[key] = res.values
        if self.progress:
            self.progress(self.evaluations, 0.5 * float(self._cache[key] @ self._cache[key]))
        if self.evaluations > self.max_evals:
            raise _Budget

    def _jacobian(self, u: np.ndarray) -> np.ndarray:
        self.jacobians += 1
        r0 = self._residuals(u)
        steps, points = [], []
        for i in range(u.size):
            h = self.diff_step if u[i] + self.diff_step <= 1.0 else -self.diff_step
            v = u.copy()
            v[i] += h
            steps.append(h)
            points.append(v)
        todo = [p for p in points if tuple(float(x) for x in p) not in self._cache]
        for p, res in zip(todo, self._pool.map([list(map(float, p)) for p in todo])):
            self._record(tuple(float(x) for x in p), res)
        return np.column_stack([(self._residuals(p) - r0) / h for p, h in zip(points, steps)])

    def run(self) -> FitResult:
        from scipy.optimize import least_squares  # noqa: PLC0415 - scipy loads only when fitting

        started = time.perf_counter()
        params = self.problem.params
        x0 = self.start or start_point(self.problem)
        x0 = [min(p.hi, max(p.lo, v)) for p, v in zip(params, x0)]
        u0 = np.array([p.to_unit(v) for p, v in zip(params, x0)])
        self._pool = make_pool(self.problem, self.jobs, self.scheduler)
        message = ""
        try:
            r0 = self._residuals(u0)
            self._penalty = np.full_like(r0, 1e3 * (float(np.max(np.abs(r0))) + 1.0))
            try:
                sol = least_squares(self._residuals, u0, jac=self._jacobian, bounds=(0.0, 1.0), method="trf",
                                    x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=self.max_evals)
                u, message = sol.x, sol.message
            except _Budget:
                u = min(self._cache, key=lambda k: float(self._cache[k] @ self._cache[k]))
                u, message = np.array(u), f"stopped at the budget of {self.max_evals} simulations"
            r = self._residuals(u)
            jac = self._jacobian_final(u)
        finally:
            self._pool.close()
        return _statistics(self.problem, u, r, jac, x0, 0.5 * float(r0 @ r0), message, self, time.perf_counter() - started)

    def _jacobian_final(self, u: np.ndarray) -> np.ndarray:
        budget, self.max_evals = self.max_evals, 10**9  # the statistics' Jacobian is always computed
        try:
            return self._jacobian(np.asarray(u, dtype=np.float64))
        finally:
            self.max_evals = budget


class _Budget(Exception):
    pass


def start_point(problem: FitProblem) -> list[float]:
    out = []
    for p in problem.params:
        spec = problem.scenario.system.instances[p.inst]
        value = spec.parameters.get(p.var, problem.scenario.system.variables[p.inst][p.var].start)
        out.append(float(value) if value is not None else 0.5 * (p.lo + p.hi))
    return out


def _t975(dof: int) -> float:
    from scipy.stats import t  # noqa: PLC0415

    return float(t.ppf(0.975, dof)) if dof > 0 else math.inf


def _statistics(problem: FitProblem, u: np.ndarray, r: np.ndarray, jac: np.ndarray, x0: list[float],
                start_cost: float, message: str, fitter: Fitter, wall: float) -> FitResult:
    params = problem.params
    m, n = jac.shape
    dof = m - n
    s2 = float(r @ r) / dof if dof > 0 else math.nan
    _uu, sv, vt = np.linalg.svd(jac, full_matrices=False)
    warnings = []
    tiny = math.sqrt(np.finfo(float).eps) * (sv[0] if sv.size else 0.0)
    inv_sv2 = np.array([1.0 / s**2 if s > tiny and s > 0 else 0.0 for s in sv])
    cov_u = s2 * (vt.T * inv_sv2) @ vt
    for k, s in enumerate(sv):
        if not s > tiny:
            weights = vt[k]
            order = np.argsort(-np.abs(weights))
            combo = " ".join(f"{weights[i]:+.2f} {params[i].key}" for i in order if abs(weights[i]) > 0.1)
            warnings.append(f"the data cannot identify the parameter combination {combo} (singular value "
                            f"{s:.3g} of the Jacobian, {s / sv[0]:.2e} of the largest): its standard error is "
                            "unbounded")
    x = [p.from_unit(v) for p, v in zip(params, u)]
    dxdu = np.array([xi * math.log(p.hi / p.lo) if p.log else p.hi - p.lo for p, xi in zip(params, x)])
    se_u = np.sqrt(np.maximum(np.diag(cov_u), 0.0))
    unbounded = {i for k, s in enumerate(sv) if not s > tiny for i in range(n) if abs(vt[k, i]) > 0.1}
    se_u = np.array([math.inf if i in unbounded else v for i, v in enumerate(se_u)])
    stderr = [float(abs(d) * s) for d, s in zip(dxdu, se_u)]
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_u / np.outer(se_u, se_u)
    np.fill_diagonal(corr, 1.0)
    tq = _t975(dof)
    ci = []
    for p, xi, su in zip(params, x, se_u):
        half = tq * su * (math.log(p.hi / p.lo) if p.log else p.hi - p.lo)
        if p.log:  # exp() overflows for an unbounded interval: it spans (0, inf) then
            ci.append((xi * math.exp(-half), xi * math.exp(half)) if half < 700.0 else (0.0, math.inf))
        else:
            ci.append((xi - half, xi + half))
    for i in range(n):
        for j in range(i + 1, n):
            if abs(corr[i, j]) > CORRELATION_WARNING and math.isfinite(corr[i, j]):
                warnings.append(f"{params[i].key} and {params[j].key} are correlated ({corr[i, j]:+.3f}): the data "
                                "determine a combination of the two better than either")
    for p, xi in zip(params, x):
        if math.isclose(xi, p.lo, rel_tol=1e-9, abs_tol=0.0) or math.isclose(xi, p.hi, rel_tol=1e-9, abs_tol=0.0):
            warnings.append(f"{p.key} = {xi:.6g} ends at a bound of [{p.lo:g}, {p.hi:g}]: the best value may lie "
                            "outside it, and its standard error is not meaningful")
    return FitResult(params, x, stderr, ci, corr, r, x0, start_cost, 0.5 * float(r @ r), s2, [float(s) for s in sv],
                     warnings, fitter.evaluations, fitter.jacobians, fitter.failed, message, wall, dof)
