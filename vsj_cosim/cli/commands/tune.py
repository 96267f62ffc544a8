"""vsj-cosim tune SCENARIO...: vary parameters within bounds to minimize a metric of the scenario(s), with
constraints on other metrics; writes the tuned scenario file(s), history.json/.csv and convergence.png."""
from __future__ import annotations

import argparse
import math
import os
import re
import shlex
import sys
import time
from pathlib import Path

from .common import add_scenario_options, fail, load, overrides_of
from .search import SearchProgress, search_option_error

EPILOG = """\
examples:
  vsj-cosim tune rated_sine --vary controller.pid.Kp=0.2:20:log --vary controller.pid.Ki=5:1000:log \\
      --objective tracking.mean --max-evals 300
  vsj-cosim tune rated_sine rated_random rated_step --objective tracking.mean --combine max \\
      --constraint "step.overshoot<=0.103" --vary controller.pid.Kp=0.2:20:log --method global --seed 1

METRIC is a [[metrics]] name of the scenario or its kind (tracking, step, final_value, value_at) when
the scenario has one metric of that kind; QUANTITY is mean/rms/max (tracking), overshoot/rise_time/
settling_time/final_error (step; rise and settling are accepted), value/spread/relative_error.
A term without SCENARIO: prefix applies to every scenario that has the metric. docs/cli.md, "tune".
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="tune parameters of any scenario's FMUs to minimize a metric (scipy.optimize)",
                       description="Minimize a metric of one or more scenarios over named parameters of their "
                                   "instances; every evaluation is one in-process master run per scenario.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="scenario file(s), or the name(s) of shipped ones (see vsj-cosim list)")
    p.add_argument("--vary", action="append", default=[], metavar="INST.VAR=LO:HI[:log]", required=True,
                   help="a Real parameter to tune within [LO, HI] (log: searched on log scale, LO > 0); repeatable")
    p.add_argument("--objective", action="append", default=[], metavar="[W*][SCENARIO:]METRIC.QUANTITY",
                   required=True, help="a term of the objective to minimize (weight W, default 1); repeatable")
    p.add_argument("--combine", choices=["sum", "max"], default="sum",
                   help="objective over the terms (one per scenario with the metric): weighted sum (default) or "
                        "the largest weighted term")
    p.add_argument("--constraint", action="append", default=[], metavar="[SCENARIO:]METRIC.QUANTITY<=BOUND",
                   help="a constraint (<=, >=, <, >) on a metric; repeatable. Handled by a penalty (see --penalty); "
                        "the reported best point is the best one that meets every constraint")
    p.add_argument("--penalty", type=float, default=10.0, metavar="W",
                   help="score = objective + W * |objective at the start| * sum of relative violations (default 10)")
    p.add_argument("--method", choices=["local", "powell", "global"], default="local",
                   help="local: Nelder-Mead with bounds and restarts (default); powell: Powell with bounds; "
                        "global: differential evolution, parallel over --jobs processes or a Dask --scheduler")
    p.add_argument("--max-evals", type=int, default=200, metavar="N", help="evaluation budget (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the global method and of the --robust samples "
                   "of [uncertainty] (default 0); local methods are deterministic without one")
    p.add_argument("--start", action="append", default=[], metavar="INST.VAR=VALUE",
                   help="start value of a varied parameter (default: the scenario's value)")
    p.add_argument("--popsize", type=int, default=8, metavar="M",
                   help="global: population of M times the number of parameters (default 8)")
    p.add_argument("--ftol", type=float, default=1e-4, help="relative score change at which a local search stops")
    p.add_argument("--jobs", type=int, metavar="N", help="global: worker processes for a generation's points; "
                   "--robust with the other methods: for a point's cases (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="global: evaluate each generation on this Dask cluster")
    p.add_argument("--robust", nargs="?", const="worst", metavar="worst|mean|pNN",
                   help="minimize the objective over an uncertainty set instead of at the nominal joint: the worst "
                        "case (default when given alone), the mean, or a percentile such as p95; the set is the "
                        "--case list, else --samples seeded samples of the scenarios' [uncertainty] (the same at "
                        "every point: common random numbers). docs/tune.md, \"Robust tuning\"")
    p.add_argument("--case", action="append", default=[], metavar="NAME:INST.VAR=V[,INST.VAR=V...]",
                   help="with --robust: a named corner case (repeatable); `NAME:` alone is the nominal joint")
    p.add_argument("--samples", type=int, metavar="N",
                   help="with --robust and no --case: the number of [uncertainty] samples (default 16), drawn "
                        "with --seed")
    p.add_argument("--suffix", default="_tuned", help="appended to each scenario's name for the tuned file "
                   "(default _tuned)")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default results/tune_<scenario name>/)")
    p.add_argument("--engine", choices=["c", "python"], default="c", help="the master's stepping loop")
    add_scenario_options(p)
    p.set_defaults(func=run)


MAX_POPSIZE = 1000
SAFE_SUFFIX = re.compile(r"[A-Za-z0-9_.+-]*")


def _unwritable(out: Path) -> str | None:
    """Why the output folder cannot be written, or None (it may not exist yet)."""
    if out.exists() and not out.is_dir():
        return f"{out} is a file, not a folder"
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        return f"cannot write into {probe}"
    return None


def run(args: argparse.Namespace) -> int:
    from ...study import tune_spec  # noqa: PLC0415 - simulation code loads only when the command runs
    from ...study.sweep_dask import DaskNotInstalled, SchedulerUnreachable  # noqa: PLC0415
    from ...study.tune import Settings, Tuner  # noqa: PLC0415
    from ...study.tune_eval import Problem  # noqa: PLC0415
    from ...study.tune_output import objective_is_fraction, write_all  # noqa: PLC0415

    problem_text = search_option_error(args)
    if problem_text:
        return fail(problem_text)
    if not 2 <= args.popsize <= MAX_POPSIZE:  # scipy holds popsize x parameters points: 1e8 took 24 GB
        return fail(f"--popsize must be between 2 and {MAX_POPSIZE}, got {args.popsize}")
    if args.seed < 0:
        return fail(f"--seed must be >= 0 (a numpy seed), got {args.seed}")
    if not SAFE_SUFFIX.fullmatch(args.suffix) or ".." in args.suffix:
        return fail(f"--suffix {args.suffix!r}: only letters, digits and _ . + - (it is part of a file name in "
                     "--out)")
    out_problem = _unwritable(args.out or Path("results"))
    if out_problem:  # found before the search, not after it
        return fail(f"--out: {out_problem}")
    if not 0 <= args.penalty < math.inf:  # nan passed `< 0` and made every score nan (tests/fuzz/tune_fuzz.py)
        return fail(f"--penalty must be a finite number >= 0, got {args.penalty:g}")
    if not 0 <= args.ftol < math.inf:
        return fail(f"--ftol must be a finite number >= 0, got {args.ftol:g}")
    if args.scheduler and args.method != "global":
        return fail("--scheduler needs --method global (the local methods evaluate one point at a time)")
    overrides = overrides_of(args)
    scenarios = [load(text, overrides, allow_large=args.allow_large) for text in args.scenarios]
    names = [sc.name for sc in scenarios]
    for sc in scenarios:
        if sc.study.sweep:
            return fail(f"{sc.path}: has a [sweep]; tune one combination (remove the sweep or fix its values "
                         "with --set)")
    if len(set(names)) != len(names):
        return fail(f"two scenarios have the same name ({', '.join(names)}): the tuned files would clash")
    # <name><suffix>.toml is written through a temporary .<file>.XXXXXXXX.part: 15 bytes more, within 255
    # (tests/fuzz/tune_fuzz.py: a 300-character suffix was an OSError traceback after the whole search)
    longest = max(len(f"{n}{args.suffix}.toml".encode()) for n in names)
    if longest > 240:
        return fail(f"--suffix {args.suffix[:40]!r}...: the tuned file's name would be {longest} bytes long, "
                    "more than the 240 a file name can have here")
    params = [tune_spec.parse_vary(item, scenarios) for item in args.vary]
    if len({p.key for p in params}) != len(params):
        return fail("a parameter is given twice with --vary")
    terms = [t for item in args.objective for t in tune_spec.parse_objective(item, scenarios)]
    constraints = [c for item in args.constraint for c in tune_spec.parse_constraint(item, scenarios)]
    problem = Problem(scenarios, params, terms, constraints, args.combine, args.engine)
    unused = [sc.name for i, sc in enumerate(scenarios) if i not in problem.used_scenarios()]
    if unused:
        return fail(f"scenario(s) {', '.join(unused)} have none of the objective's or constraints' metrics")
    if args.robust is None and (args.case or args.samples is not None):
        return fail("--case and --samples need --robust [worst|mean|pNN]")
    if args.robust is None and any(scenarios[i].study.uncertainty for i in problem.used_scenarios()):
        print("note: the scenario's [uncertainty] is not used: this tunes the nominal joint (--robust tunes over "
              "it)", file=sys.stderr)
    if args.robust is not None:
        problem.robust = tune_spec.parse_robust(args.robust)
        cases = _robust_cases(args, problem)
        if isinstance(cases, str):
            return fail(cases)
        problem.cases = cases
    start = problem.start_point()
    for item in args.start:
        p, value = tune_spec.parse_start(item, params)
        start[params.index(p)] = value
    for p, x in zip(params, start):
        if not p.lo <= x <= p.hi:
            print(f"note: the start value {x:g} of {p.key} lies outside [{p.lo:g}, {p.hi:g}]; the search starts "
                  "at the nearest bound", file=sys.stderr)
    settings = Settings(method=args.method, max_evals=args.max_evals, seed=args.seed, penalty=args.penalty,
                        ftol=args.ftol, popsize=args.popsize, jobs=args.jobs, scheduler=args.scheduler,
                        start=start)
    command = "vsj-cosim tune " + shlex.join(_argv_of(args))
    out = args.out or Path("results") / f"tune_{names[0]}"
    print(f"tune {', '.join(names)}: {len(params)} parameter(s), {len(terms)} objective term(s) ({args.combine}), "
          f"{len(constraints)} constraint(s); method {args.method}, at most {args.max_evals} evaluations")
    if problem.cases:
        source = "named cases" if args.case else f"samples of [uncertainty] (seed {args.seed})"
        print(f"  robust: {problem.robust} over {len(problem.cases)} {source}; every evaluation runs each case "
              f"({len(problem.cases) * len(problem.used_scenarios())} runs)")
    bar = SearchProgress("tune", "eval", "eval", "best")
    started = time.perf_counter()
    try:
        outcome = Tuner(problem, settings,
                        progress=lambda n, budget, best, elapsed: bar(n, best, budget, elapsed)).run()
    except (DaskNotInstalled, SchedulerUnreachable) as exc:
        bar.done()
        return fail(f"--scheduler: {exc}")
    finally:
        bar.done()
    files = write_all(out, problem, settings, outcome, command, overrides, args.suffix)
    _report(outcome, time.perf_counter() - started, out, files, objective_is_fraction(problem))
    if outcome.stopped == "interrupted":
        print("vsj-cosim: interrupted (the evaluations so far are written)", file=sys.stderr)
        return 130
    if outcome.best_evaluation.failed:
        return _fail_run("every evaluation failed; the first error: " + outcome.history[0].error)
    return 0 if outcome.feasible else 1


def _robust_cases(args: argparse.Namespace, problem) -> list | str:
    """The uncertainty set of --robust: the --case list, else --samples samples of each used scenario's
    [uncertainty] (sample k of every scenario together make case k); a message when it cannot be made."""
    from ...study import tune_spec  # noqa: PLC0415
    from ...study.montecarlo import draw_samples  # noqa: PLC0415

    if args.case:
        if args.samples is not None:
            return "--samples draws from [uncertainty]; with --case the cases are the set"
        cases = [tune_spec.parse_case(item, problem.scenarios) for item in args.case]
        if len({c.name for c in cases}) != len(cases):
            return "two --case options have the same name"
    else:
        n = 16 if args.samples is None else args.samples
        if n < 1:
            return f"--samples must be >= 1, got {n}"
        used = problem.used_scenarios()
        missing = [problem.scenarios[i].name for i in used if not problem.scenarios[i].study.uncertainty]
        if missing:
            return (f"--robust without --case samples the scenarios' [uncertainty], which {', '.join(missing)} "
                    "lacks (add the section, or give --case NAME:INST.VAR=V,...)")
        drawn = {i: draw_samples(problem.scenarios[i], n, args.seed) for i in used}
        for i, samples in drawn.items():
            bad = next((s for s in samples if s.error), None)
            if bad is not None:
                return f"{problem.scenarios[i].name}: {bad.label} {bad.error} (another --seed draws other samples)"
        cases = [tune_spec.Case(drawn[used[0]][k].label, {i: dict(drawn[i][k].values) for i in used})
                 for k in range(n)]
    varied = {p.key for p in problem.params}
    clash = sorted(varied & {key for c in cases for key in c.flat()})
    if clash:
        return f"{', '.join(clash)} is both varied (--vary) and uncertain (--case or [uncertainty])"
    return cases


def _argv_of(args: argparse.Namespace) -> list[str]:
    """The command line in one canonical order, options at their defaults left out (and --out, which does not
    change the result): the same tuning gives the same text in the tuned file's note however it was typed."""
    out = list(args.scenarios)
    for flag, items in (("--set", overrides_of(args)), ("--vary", args.vary), ("--start", args.start),
                        ("--objective", args.objective), ("--constraint", args.constraint), ("--case", args.case)):
        for item in items:
            out += [flag, item]
    defaults = {"combine": "sum", "penalty": 10.0, "method": "local", "seed": 0, "max_evals": 200, "popsize": 8,
                "ftol": 1e-4, "engine": "c", "suffix": "_tuned", "robust": None, "samples": None}
    for key, default in defaults.items():
        value = getattr(args, key)
        if value != default or key in ("method", "max_evals"):
            out += [f"--{key.replace('_', '-')}", str(value)]
    return out


def _fail_run(message: str) -> int:
    print(f"vsj-cosim: error: {message}", file=sys.stderr)
    return 1


def _report(outcome, wall: float, out: Path, files: list[str], fraction: bool = False) -> None:
    start, best = outcome.history[outcome.start], outcome.best_evaluation
    n = len(outcome.history)
    pct = (lambda v: f" ({100 * v:.4g} %)" if v == v else "") if fraction else (lambda _v: "")  # as run prints it
    print(f"  {n} evaluations in {wall:.1f} s ({n / wall if wall > 0 else 0:.1f} eval/s); {outcome.stopped}")
    print(f"  start (eval 1): objective {start.objective:.6g}{pct(start.objective)}"
          + ("" if start.feasible else " (infeasible)"))
    print(f"  best (eval {outcome.best + 1}): objective {best.objective!r}{pct(best.objective)}"
          + ("" if outcome.feasible else " -- NO evaluation met every constraint"))
    for key, value in best.params.items():
        print(f"    {key} = {value!r}")
    for label, value in list(best.terms.items()) + list(best.constraints.items()):
        print(f"    {label}: {value:.6g}")
    if best.cases:
        worst = max(best.cases, key=lambda name: best.cases[name]["objective"])
        print(f"    cases: {len(best.cases)}, the worst {worst} ({best.cases[worst]['objective']:.6g})")
    print(f"wrote {out}/: {', '.join(files)}")
