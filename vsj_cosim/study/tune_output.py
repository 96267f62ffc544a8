"""What `vsj-cosim tune` writes into its output folder:

- <name><suffix>.toml per scenario: the scenario file as given (with the command's --set overrides
  applied) and the best values written in, plus a note saying how they were found. Values are written
  with repr(), so loading the file gives the very floats that were evaluated, and running it gives the
  reported metrics bit for bit.
- history.json (the set-up, the start and best points, every evaluation) and history.csv (one row per
  evaluation: parameters, objective, score, feasibility, every term and constraint value, wall times).
- convergence.png: every evaluation's objective and the best feasible objective so far;
- report.html: the search on one offline page (output.report_pages): the best point against the start,
  each case's value of a --robust tune, the convergence chart and the sortable history.
"""
from __future__ import annotations

import csv
import io
import textwrap
from pathlib import Path

from ..output.atomic import write_png, write_text
from ..output.report_pages import tune_page
from .tune import Outcome, Settings
from .found_output import scenario_with_values, write_json
from .tune_eval import Evaluation, Problem


def tuned_scenario_text(problem: Problem, index: int, best: Evaluation, overrides: list[str], suffix: str,
                        note: str) -> tuple[str, str]:
    """(file name, TOML text) of scenario `index` with the best values."""
    sc = problem.scenarios[index]
    return scenario_with_values(sc, {p.key: best.params[p.key] for p in problem.params}, overrides,
                                f"{sc.name}{suffix}", "[tuned by vsj-cosim tune]",
                                f"# Tuned from {sc.path.name} by vsj-cosim tune (see the last note).\n", note)


def describe_best(problem: Problem, outcome: Outcome, command: str) -> str:
    """The note of a tuned file: how its values were found (the values themselves are in its parameters)."""
    best = outcome.best_evaluation
    terms = ", ".join(f"{k} = {v:.6g}" for k, v in best.terms.items())
    state = "" if outcome.feasible else " (NO evaluation met every constraint: the least infeasible one)"
    robust = f" ({problem.robust} over {len(problem.cases)} cases, each case's value in history.json)" \
        if problem.cases else ""
    return (f"Parameters {', '.join(best.params)} tuned with `{command}`: objective {best.objective!r}{robust} "
            f"({terms}), evaluation {outcome.best + 1} of {len(outcome.history)}{state}.")


def history_dict(problem: Problem, settings: Settings, outcome: Outcome, command: str) -> dict:
    def row(i: int, ev: Evaluation) -> dict:
        return {"eval": i + 1, "params": ev.params, "objective": ev.objective, "score": outcome.scores[i],
                "feasible": ev.feasible, "violation": ev.violation, "terms": ev.terms,
                "constraints": ev.constraints, "seconds": ev.seconds, "warnings": ev.warnings, "error": ev.error,
                **({"cases": ev.cases} if ev.cases else {})}

    return {"command": command, "method": settings.method, "seed": settings.seed, "max_evals": settings.max_evals,
            "penalty": settings.penalty, "objective_scale": outcome.objective_scale, "combine": problem.combine,
            "scenarios": [str(problem.scenarios[i].path) for i in problem.used_scenarios()],
            "parameters": [{"name": p.key, "lo": p.lo, "hi": p.hi, "log": p.log} for p in problem.params],
            "terms": [{"weight": t.weight, "metric": t.ref.label} for t in problem.terms],
            "constraints": [c.label for c in problem.constraints],
            **({"robust": problem.robust, "cases": [{"name": c.name, "values": c.flat()} for c in problem.cases]}
               if problem.cases else {}),
            "evaluations_run": len(outcome.history), "stopped": outcome.stopped, "wall_time_s": outcome.wall_time,
            "start": row(outcome.start, outcome.history[outcome.start]),
            "best": row(outcome.best, outcome.best_evaluation), "best_feasible": outcome.feasible,
            "history": [row(i, ev) for i, ev in enumerate(outcome.history)]}


def history_csv(problem: Problem, outcome: Outcome) -> str:
    terms = [t.ref.label for t in problem.terms]
    cons = [c.label for c in problem.constraints]
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    cases = [c.name for c in problem.cases]  # robust: each case's objective, after the combined terms
    out.writerow(["eval", "elapsed_s", "eval_s", *[p.key for p in problem.params], "objective", "score",
                  "feasible", *terms, *cons, *[f"case {name}" for name in cases], "error"])
    elapsed = 0.0
    for i, ev in enumerate(outcome.history):
        elapsed += ev.seconds
        out.writerow([i + 1, f"{elapsed:.4f}", f"{ev.seconds:.4f}", *[repr(ev.params[p.key]) for p in problem.params],
                      repr(ev.objective), repr(outcome.scores[i]), int(ev.feasible),
                      *[repr(ev.terms.get(k, float("nan"))) for k in terms],
                      *[repr(ev.constraints.get(k, float("nan"))) for k in cons],
                      *[repr(ev.cases.get(name, {}).get("objective", float("nan"))) for name in cases], ev.error])
    return buf.getvalue()


# The metric quantities that are fractions (metrics.evaluate gives them unit "1"; the run's table prints them in %)
FRACTIONS = {"tracking": {"mean", "rms", "max"}, "step": {"overshoot"}, "final_value": {"relative_error"}}


def objective_is_fraction(problem: Problem) -> bool:
    """Whether every objective term is a fraction, so that the objective (a weighted sum or max) is one too."""
    return all(t.ref.quantity in FRACTIONS.get(problem.scenarios[t.ref.scenario].study.metrics[t.ref.index].kind, ())
               for t in problem.terms)


def plot_convergence(outcome: Outcome, title: str, path: Path, percent: bool = False) -> None:
    """Objective per evaluation (integer ticks: evaluations are counted); in % when it is a fraction, as the
    run's metrics table prints it."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    from matplotlib.ticker import MaxNLocator  # noqa: PLC0415

    n = range(1, len(outcome.history) + 1)
    scale = 100.0 if percent else 1.0
    obj = [scale * ev.objective for ev in outcome.history]
    feas = [ev.feasible for ev in outcome.history]
    best, running = [], float("nan")
    for ev in outcome.history:
        if ev.feasible and not scale * ev.objective >= running:
            running = scale * ev.objective
        best.append(running)
    fig, ax = plt.subplots(figsize=(7, 4))
    spans = [(i, [c["objective"] for c in ev.cases.values() if c["objective"] == c["objective"]])
             for i, ev in zip(n, outcome.history) if ev.cases]
    if spans:  # robust: the range of the case objectives behind each evaluation's combined objective
        ax.vlines([i for i, v in spans if v], [min(v) for _i, v in spans if v], [max(v) for _i, v in spans if v],
                  color="tab:gray", alpha=0.35, lw=1, label="cases (lowest .. highest)")
    ax.plot([i for i, f in zip(n, feas) if f], [o for o, f in zip(obj, feas) if f], ".", ms=4, color="tab:blue",
            label="evaluation (feasible)")
    if not all(feas):
        ax.plot([i for i, f in zip(n, feas) if not f], [o for o, f in zip(obj, feas) if not f], "x", ms=4,
                color="tab:gray", label="evaluation (constraint violated or failed)")
    ax.plot(list(n), best, "-", color="tab:red", label="best feasible so far")
    finite = [o for o in obj if o == o]
    if finite and min(finite) > 0 and max(finite) / min(finite) > 20:
        ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective [%]" if percent else "objective")
    ax.set_title("\n".join(textwrap.wrap(title, 80)[:3]), fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    write_png(fig, path)


def write_all(out: Path, problem: Problem, settings: Settings, outcome: Outcome, command: str,
              overrides: list[str], suffix: str = "_tuned") -> list[str]:
    """Every output file into `out`; returns their names."""
    out.mkdir(parents=True, exist_ok=True)
    note = describe_best(problem, outcome, command)
    names = []
    for i in problem.used_scenarios():
        name, text = tuned_scenario_text(problem, i, outcome.best_evaluation, overrides, suffix, note)
        write_text(out / name, text)
        names.append(name)
    history = history_dict(problem, settings, outcome, command)
    write_json(out / "history.json", history)
    write_text(out / "history.csv", history_csv(problem, outcome))
    labels = " + ".join(t.ref.label for t in problem.terms) if problem.combine == "sum" else \
        "max(" + ", ".join(t.ref.label for t in problem.terms) + ")"
    if problem.cases:
        labels = f"{problem.robust} over {len(problem.cases)} cases of {labels}"
    percent = objective_is_fraction(problem)
    plot_convergence(outcome, f"vsj-cosim tune ({settings.method}): {labels}", out / "convergence.png",
                     percent=percent)
    write_text(out / "report.html", tune_page(history, percent))
    return names + ["history.json", "history.csv", "convergence.png", "report.html"]
