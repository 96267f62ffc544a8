"""One evaluation of a tuning problem: the scenarios run in-process with the varied values, their metrics,
the combined objective and the constraint values.

Problem is plain data (scenarios, parameters, terms, constraints), so it pickles to worker processes and
Dask workers; Problem.evaluate is the whole work of one evaluation and depends only on the point x, so
the result does not depend on where or in which order it runs.

Objective: combine = "sum" gives sum_i w_i m_i, "max" gives max_i w_i m_i over every term i (one per
scenario that has the term's metric). A run that fails, or a term that cannot be computed (NaN), makes the
evaluation failed: objective NaN.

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
from ..system.scenario import InstanceSpec, Scenario
from .metrics import evaluate
from .tune_spec import Constraint, Param, Term

COMBINE = ("sum", "max")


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

    def used_scenarios(self) -> list[int]:
        return sorted({t.ref.scenario for t in self.terms} | {c.ref.scenario for c in self.constraints})

    def values_at(self, x: list[float]) -> dict[str, float]:
        return {p.key: float(v) for p, v in zip(self.params, x)}

    def scenario_at(self, i: int, x: list[float]) -> Scenario:
        """Scenario i with the varied values set (a copy: the loaded scenarios stay as they are)."""
        base = self.scenarios[i]
        sc = copy.copy(base)
        sc.instances = {n: InstanceSpec(s.fmu, dict(s.parameters), s.fmu_ref, list(s.logging))
                        for n, s in base.instances.items()}
        for p, v in zip(self.params, x):
            if p.inst in sc.instances:
                sc.instances[p.inst].parameters[p.var] = float(v)
        return sc

    def start_point(self) -> list[float]:
        """The values the scenarios hold (first scenario that has the instance; else the FMU's start value)."""
        out = []
        for p in self.params:
            sc = next(s for s in self.scenarios if p.inst in s.instances)
            value = sc.instances[p.inst].parameters.get(p.var, sc.variables[p.inst][p.var].start)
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
        metrics: dict[tuple[int, int, str], float] = {}
        warnings, errors = 0, []
        for i in self.used_scenarios():
            sc = self.scenario_at(i, x)
            messages: list[str] = []
            try:
                result = run_scenario(sc, log=messages.append, engine=self.engine,
                                      instances=instances if sc.reuse_instances else None)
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
                    value = float(evaluate(sc.metrics[ref.index], result).values.get(ref.quantity, float("nan")))
                except (ValueError, IndexError, ZeroDivisionError):
                    value = float("nan")
                metrics[(ref.scenario, ref.index, ref.quantity)] = value
        nan = float("nan")

        def value_of(ref) -> float:
            return metrics.get((ref.scenario, ref.index, ref.quantity), nan)

        term_values = [value_of(t.ref) for t in self.terms]
        con_values = [value_of(c.ref) for c in self.constraints]
        return Evaluation(params=self.values_at(x), objective=self.combine_terms(term_values),
                          terms={t.ref.label: v for t, v in zip(self.terms, term_values)},
                          constraints={c.label: v for c, v in zip(self.constraints, con_values)},
                          violation=math.fsum(c.violation(v) for c, v in zip(self.constraints, con_values)),
                          error="; ".join(errors), seconds=time.perf_counter() - started, warnings=warnings)


def evaluate_remote(problem: Problem, x: list[float]) -> Evaluation:
    """The task of a pool or Dask worker (a module-level function: it pickles by reference), with the
    worker's kept instances."""
    from .sweep import WORKER_INSTANCES  # noqa: PLC0415 - the one store of a worker process

    return problem.evaluate(x, instances=WORKER_INSTANCES)
