"""One evaluation of a tuning problem: the scenarios run in-process with the varied values, their metrics,
the combined objective and the constraint values.

Problem is plain data (scenarios, parameters, terms, constraints), so it pickles to worker processes and
Dask workers; Problem.evaluate is the whole work of one evaluation and depends only on the point x, so
the result does not depend on where or in which order it runs.

Objective: combine = "sum" gives sum_i w_i m_i, "max" gives max_i w_i m_i over every term i (one per
scenario that has the term's metric). A run that fails, or a term that cannot be computed (NaN), makes the
evaluation failed: objective NaN.

Robust (`tune --robust`): with cases (named corner cases, or a fixed seeded sample set of the scenarios'
[uncertainty]: the same cases at every point, common random numbers, so the objective the search sees is a
smooth function of the point), every case runs the used scenarios with its values set; the case's objective
is the combination above, and the evaluation's objective is the robust combination over the cases
(vsj_cosim.study.tune_spec.robust_value: the worst, the mean, or a percentile). Each constraint's value is
combined over the cases the same way, on its own side (worst: the largest value for <=, the smallest for
>=; pNN: the NN-th percentile for <=, the (100 - NN)-th for >=). Evaluation.cases keeps every case's values.

Instances: the evaluations run the same scenarios one after another, so each process keeps the instances
of a run that ended complete and resets them (fmi2Reset / fmi3Reset) for its next evaluation instead of
instantiating afresh, as a sweep worker does (vsj_cosim.fmi.instance_cache; the Tuner's own store in the
serial search, vsj_cosim.study.sweep.WORKER_INSTANCES in a pool or Dask worker). The results are the same
bit for bit; experiment.reuse_instances = false in a scenario turns it off for that scenario.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

from ..errors import SimulationError
from ..fmi.instance_cache import InstanceCache
from ..master.run import run_scenario
from ..system.scenario import Scenario
from .metrics import evaluate
from .tune_spec import Case, Constraint, Param, Term, robust_value

COMBINE = ("sum", "max")
# One case's runs: metric value by (scenario, metric index, quantity), FMU messages, errors.
CaseRun = tuple[dict[tuple[int, int, str], float], int, list[str]]


@dataclass
class Evaluation:
    """What one point gave. `terms` / `constraints`: label -> metric value; `violation`: the sum of the
    constraints' relative violations (0 = feasible)."""
    params: dict[str, float]
    objective: float
    terms: dict[str, float] = field(default_factory=dict)
    constraints: dict[str, float] = field(default_factory=dict)
    violation: float = 0.0
    error: str = ""
    seconds: float = 0.0
    warnings: int = 0
    # robust: case name -> {"objective", "terms", "constraints"} of that case (empty without cases)
    cases: dict[str, dict] = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        return bool(self.error) or self.objective != self.objective

    @property
    def feasible(self) -> bool:
        return not self.failed and self.violation == 0.0


@dataclass
class Problem:
    scenarios: list[Scenario]
    params: list[Param]
    terms: list[Term]
    constraints: list[Constraint]
    combine: str = "sum"
    engine: str = "c"
    cases: list[Case] = field(default_factory=list)  # robust: the uncertainty set (empty: the nominal only)
    robust: str = "worst"                            # worst | mean | pNN, over the cases

    def used_scenarios(self) -> list[int]:
        return sorted({t.ref.scenario for t in self.terms} | {c.ref.scenario for c in self.constraints})

    def values_at(self, x: list[float]) -> dict[str, float]:
        return {p.key: float(v) for p, v in zip(self.params, x)}

    def scenario_at(self, i: int, x: list[float]) -> Scenario:
        """Scenario i with the varied values set (a copy: the loaded scenarios stay as they are)."""
        base = self.scenarios[i]
        sc = base.with_system(instances=base.system.copied_instances())
        for p, v in zip(self.params, x):
            if p.inst in sc.system.instances:
                sc.system.instances[p.inst].parameters[p.var] = float(v)
        return sc

    def start_point(self) -> list[float]:
        """The values the scenarios hold (first scenario that has the instance; else the FMU's start value)."""
        out = []
        for p in self.params:
            sc = next(s for s in self.scenarios if p.inst in s.system.instances)
            value = sc.system.instances[p.inst].parameters.get(p.var, sc.system.variables[p.inst][p.var].start)
            out.append(float(value) if value is not None else 0.5 * (p.lo + p.hi))
        return out

    def combine_terms(self, values: list[float]) -> float:
        weighted = [t.weight * v for t, v in zip(self.terms, values)]
        if any(v != v for v in weighted):
            return float("nan")
        return max(weighted) if self.combine == "max" else math.fsum(weighted)

    def evaluate(self, x: list[float], instances: InstanceCache | None = None) -> Evaluation:
        """instances: the process's kept instances to reset (None: every run instantiates afresh)."""
        started = time.perf_counter()
        x = [float(v) for v in x]
        if not self.cases:
            metrics, warnings, errors = self._run(x, None, instances)
            term_values, con_values = self._values(metrics)
            return Evaluation(params=self.values_at(x), objective=self.combine_terms(term_values),
                              terms={t.ref.label: v for t, v in zip(self.terms, term_values)},
                              constraints={c.label: v for c, v in zip(self.constraints, con_values)},
                              violation=math.fsum(c.violation(v) for c, v in zip(self.constraints, con_values)),
                              error="; ".join(errors), seconds=time.perf_counter() - started, warnings=warnings)
        runs = [self.run_case(x, k, instances) for k in range(len(self.cases))]
        return self.combine_cases(x, runs, time.perf_counter() - started)

    def failed(self, x: list[float], reason: str) -> Evaluation:
        """The evaluation at x when its worker process died running it (vsj_cosim.study.forked_pool): failed, as
        one whose run raises, so the search scores it +inf and goes on."""
        return Evaluation(params=self.values_at([float(v) for v in x]), objective=float("nan"), error=reason)

    def run_case(self, x: list[float], k: int, instances: InstanceCache | None = None) -> CaseRun:
        """The runs of case k at x: (metric values by reference, FMU messages, errors). The unit of work a
        robust local search spreads over its worker processes (vsj_cosim.study.tune)."""
        return self._run([float(v) for v in x], self.cases[k], instances)

    def combine_cases(self, x: list[float], runs: list[CaseRun], seconds: float) -> Evaluation:
        """The evaluation at x from every case's runs (in the order of self.cases)."""
        per_case: dict[str, dict] = {}
        term_rows, con_rows, errors, warnings = [], [], [], 0
        for case, (metrics, w, errs) in zip(self.cases, runs):
            warnings += w
            errors += [f"case {case.name}: {e}" for e in errs]
            term_values, con_values = self._values(metrics)
            term_rows.append(term_values)
            con_rows.append(con_values)
            per_case[case.name] = {"objective": self.combine_terms(term_values),
                                   "terms": {t.ref.label: v for t, v in zip(self.terms, term_values)},
                                   "constraints": {c.label: v for c, v in zip(self.constraints, con_values)}}
        objective = robust_value([c["objective"] for c in per_case.values()], self.robust)
        terms = {t.ref.label: robust_value([row[j] for row in term_rows], self.robust)
                 for j, t in enumerate(self.terms)}
        cons = [robust_value([row[j] for row in con_rows], self.robust, upper=c.op in ("<=", "<"))
                for j, c in enumerate(self.constraints)]
        return Evaluation(params=self.values_at([float(v) for v in x]), objective=objective, terms=terms,
                          constraints={c.label: v for c, v in zip(self.constraints, cons)},
                          violation=math.fsum(c.violation(v) for c, v in zip(self.constraints, cons)),
                          error="; ".join(errors), seconds=seconds, warnings=warnings, cases=per_case)

    def _run(self, x: list[float], case: Case | None, instances: InstanceCache | None) -> CaseRun:
        """Every used scenario at x (with the case's values set): (metric values by reference, FMU messages,
        errors)."""
        metrics: dict[tuple[int, int, str], float] = {}
        warnings, errors = 0, []
        for i in self.used_scenarios():
            sc = self.scenario_at(i, x)
            if case is not None:
                for key, value in case.values.get(i, {}).items():
                    inst, var = key.split(".", 1)
                    sc.system.instances[inst].parameters[var] = value
            messages: list[str] = []
            try:
                result = run_scenario(sc, log=messages.append, engine=self.engine,
                                      instances=instances if sc.options.reuse_instances else None)
            except SimulationError as exc:
                errors.append(f"{sc.name}: {exc}")
                continue
            except Exception as exc:  # e.g. an FMU that refuses the values at instantiation
                errors.append(f"{sc.name}: {type(exc).__name__}: {exc}")
                continue
            warnings += len(messages)
            for ref in [t.ref for t in self.terms] + [c.ref for c in self.constraints]:
                if ref.scenario != i:
                    continue
                try:
                    value = float(evaluate(sc.study.metrics[ref.index], result).values.get(ref.quantity, float("nan")))
                except (ValueError, IndexError, ZeroDivisionError):
                    value = float("nan")
                metrics[(ref.scenario, ref.index, ref.quantity)] = value
        return metrics, warnings, errors

    def _values(self, metrics: dict[tuple[int, int, str], float]) -> tuple[list[float], list[float]]:
        nan = float("nan")

        def value_of(ref) -> float:
            return metrics.get((ref.scenario, ref.index, ref.quantity), nan)

        return [value_of(t.ref) for t in self.terms], [value_of(c.ref) for c in self.constraints]


def run_case_remote(problem: Problem, x: list[float], k: int) -> CaseRun:
    """A pool worker's task in a robust local search: one case of one point."""
    from .sweep import WORKER_INSTANCES  # noqa: PLC0415

    return problem.run_case(x, k, instances=WORKER_INSTANCES)


def evaluate_remote(problem: Problem, x: list[float]) -> Evaluation:
    """The task of a pool or Dask worker (a module-level function: it pickles by reference), with the
    worker's kept instances."""
    from .sweep import WORKER_INSTANCES  # noqa: PLC0415 - the one store of a worker process

    return problem.evaluate(x, instances=WORKER_INSTANCES)
