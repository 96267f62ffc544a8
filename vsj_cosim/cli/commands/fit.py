"""vsj-cosim fit SCENARIO --data FILE.csv --estimate INST.VAR=LO:HI[:log] ...: estimate parameters of a
scenario's FMUs so that its matched variables reproduce a recording (weighted nonlinear least squares by
co-simulation); writes fit.json, the fitted scenario file and fit.png."""
from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from pathlib import Path

from .common import add_scenario_options, fail, load, overrides_of
from .search import SearchProgress, search_option_error

EPILOG = """\
examples:
  vsj-cosim fit rated_step --data scenarios/data/rated_step_recording.csv \\
      --estimate plant.adjMotor.J=1e-7:1e-4:log --estimate plant.clamp.f=0.01:0.5:log \\
      --drive plant.tau_R --match plant.theta_R_meas

The recording: a `time` column, then columns named as the scenario's variables (or --match/--drive
INST.VAR=COLUMN), optionally `name [unit]`. docs/fit.md has a worked example, docs/cli.md the options.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit", help="estimate FMU parameters from a recording (weighted nonlinear least squares)",
                       description="Fit parameters of a scenario's instances to a recording: weighted nonlinear "
                                   "least squares (scipy.optimize.least_squares), residuals by co-simulation.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file, or the name of a shipped one")
    p.add_argument("--data", type=Path, required=True, metavar="FILE.csv", help="the recording (CSV, a time column)")
    p.add_argument("--estimate", action="append", default=[], required=True, metavar="INST.VAR=LO:HI[:log]",
                   help="a Real parameter to estimate within [LO, HI] (log: searched on log scale); repeatable")
    p.add_argument("--match", action="append", default=[], metavar="INST.VAR[=COLUMN]",
                   help="compare this variable with the recording's column (default: the column of its name); "
                        "repeatable. Default: every column named as a variable that is not an input")
    p.add_argument("--drive", action="append", default=[], metavar="INST.VAR[=COLUMN]",
                   help="a recorded input: the column drives this input (its connection is replaced); row k is "
                        "the value applied from t_k to t_k+1; repeatable")
    p.add_argument("--noise", action="append", default=[], metavar="COLUMN=SIGMA",
                   help="the noise scale of a matched column, in its unit (weight 1/SIGMA); default: estimated "
                        "from the recording's second differences")
    p.add_argument("--start", action="append", default=[], metavar="INST.VAR=VALUE",
                   help="start value of an estimated parameter (default: the scenario's value)")
    p.add_argument("--max-evals", type=int, default=400, metavar="N",
                   help="budget of simulations (default 400; the final Jacobian is always computed)")
    p.add_argument("--diff-step", type=float, default=1e-3, metavar="H",
                   help="forward-difference step on the unit cube of the bounds (default 1e-3)")
    p.add_argument("--jobs", type=int, metavar="N", help="worker processes for the Jacobian (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the Jacobian's simulations on this Dask cluster")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default results/fit_<scenario name>/)")
    p.add_argument("--engine", choices=["c", "python"], default="c", help="the master's stepping loop")
    add_scenario_options(p)
    p.set_defaults(func=run)


def _pairs(items: list[str]) -> list[tuple[str, str]]:
    out = []
    for item in items:
        key, sep, column = item.partition("=")
        out.append((key.strip(), column.strip() if sep else key.strip()))
    return out


def run(args: argparse.Namespace) -> int:
    from ...errors import ScenarioError  # noqa: PLC0415
    from ...study import recording as rec_mod  # noqa: PLC0415 - simulation code loads only when the command runs
    from ...study.driven import check_input, drive  # noqa: PLC0415
    from ...study.fit import FitFailed, Fitter, FitProblem, Match, start_point  # noqa: PLC0415
    from ...study.fit_output import column_rms, write_all  # noqa: PLC0415
    from ...study.sweep_dask import DaskNotInstalled, SchedulerUnreachable  # noqa: PLC0415
    from ...study.tune_spec import parse_start, parse_vary  # noqa: PLC0415

    problem_text = search_option_error(args)
    if problem_text:
        return fail(problem_text)
    if not 0 < args.diff_step < 0.5:
        return fail(f"--diff-step must lie in (0, 0.5), got {args.diff_step:g}")
    overrides = overrides_of(args)
    sc = load(args.scenario, overrides, allow_large=args.allow_large, quiet=args.quiet)
    if sc.study.sweep:
        return fail(f"{sc.path}: has a [sweep]; fit one combination (remove the sweep or fix its values with --set)")
    recording = rec_mod.read_recording(args.data)
    params = [parse_vary(item, [sc], "--estimate") for item in args.estimate]
    if len({p.key for p in params}) != len(params):
        return fail("a parameter is given twice with --estimate")
    drives = _pairs(args.drive)
    for key, _column in drives:
        check_input(sc, key, "--drive")
    rec_mod.check_columns(recording, sc, drives, "--drive")
    driven_columns = {c for _k, c in drives}
    matches = _pairs(args.match) if args.match else [
        (c, c) for c in recording.columns
        if c not in driven_columns and "." in c and c.split(".", 1)[0] in sc.system.instances
        and c.split(".", 1)[1] in sc.system.variables[c.split(".", 1)[0]]
        and sc.system.variables[c.split(".", 1)[0]][c.split(".", 1)[1]].causality != "input"]
    if not matches:
        raise ScenarioError(recording.path, "--match", "no column is named as a variable of the scenario: name the "
                            f"compared variables with --match INST.VAR=COLUMN (columns: {', '.join(recording.columns)})")
    rec_mod.check_columns(recording, sc, matches, "--match")
    for key, _column in matches:
        inst, var = key.split(".", 1)
        if sc.system.variables[inst][var].type not in ("Real", "Integer"):
            raise ScenarioError(sc.path, f"--match {key}", f"'{key}' is {sc.system.variables[inst][var].type}: only numeric "
                                "variables can be fitted")
    sigmas = {}
    for item in args.noise:
        column, sep, text = item.partition("=")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sep or not math.isfinite(value) or value <= 0:
            return fail(f"--noise {item}: expected COLUMN=SIGMA with SIGMA > 0 (in the column's unit)")
        if column.strip() not in {c for _k, c in matches}:
            return fail(f"--noise {item}: '{column.strip()}' is not a matched column "
                         f"({', '.join(c for _k, c in matches)})")
        sigmas[column.strip()] = value
    match_specs = []
    for key, column in matches:
        if column in sigmas:
            match_specs.append(Match(key, column, sigmas[column], "given"))
            continue
        sigma = rec_mod.noise_scale(recording.columns[column])
        if not sigma > 0:
            raise ScenarioError(recording.path, f"column '{column}'", "its noise scale cannot be estimated (the "
                                "signal's second differences are mostly zero: quantized or noiseless); give it "
                                f"with --noise {column}=SIGMA")
        match_specs.append(Match(key, column, sigma, "estimated"))
    notes: list[str] = []
    run_sc = sc
    if drives:
        run_sc, notes = drive(sc, {key: (recording.time, recording.columns[column]) for key, column in drives},
                              recording.path)
    problem = FitProblem(run_sc, params, match_specs, recording, args.engine)
    if problem.grid.note:
        notes.append(problem.grid.note)
    start = None
    if args.start:
        start = start_point(problem)
        for item in args.start:
            p, value = parse_start(item, params)
            start[params.index(p)] = value
    if problem.size <= len(params):
        return fail(f"{recording.path}: {problem.size} residuals cannot determine {len(params)} parameters")
    command = "vsj-cosim fit " + shlex.join(_argv_of(args))
    out = args.out or Path("results") / f"fit_{sc.name}"
    if not args.quiet:
        print(f"fit {sc.name} to {recording.path.name}: {len(params)} parameter(s), {len(match_specs)} matched "
              f"column(s) x {recording.time.size} samples")
        for m in match_specs:
            print(f"  {m.key} ~ {m.column}: noise scale {m.sigma:.4g} ({m.sigma_source})")
        for note in notes:
            print(f"  note: {note}")
    started = time.perf_counter()
    bar = SearchProgress("fit", "simulation", "sim", "lowest cost")
    try:
        result = Fitter(problem, jobs=args.jobs, scheduler=args.scheduler, diff_step=args.diff_step,
                        max_evals=args.max_evals, start=start, progress=bar).run()
    except (DaskNotInstalled, SchedulerUnreachable) as exc:
        return fail(f"--scheduler: {exc}")
    except FitFailed as exc:
        print(f"vsj-cosim: error: the simulation at the start point failed: {exc}", file=sys.stderr)
        return 1
    finally:
        bar.done()
    files = write_all(out, problem, result, sc, command, overrides, notes)
    wall = time.perf_counter() - started
    print(f"  {result.evaluations} simulations ({result.jacobians} Jacobians) in {wall:.1f} s; {result.message}")
    for p, v, s, (lo, hi) in zip(result.params, result.values, result.stderr, result.ci95):
        rel = f" ({100 * s / abs(v):.2g} %)" if v else ""
        print(f"    {p.key} = {v!r} +- {s:.3g}{rel}, 95 % interval [{lo:.6g}, {hi:.6g}]")
    for column, value in column_rms(problem, result).items():
        print(f"    residual RMS {column}: {value:.4g}")
    for warning in result.warnings:
        print(f"  warning: {warning}", file=sys.stderr)
    print(f"wrote {out}/: {', '.join(files)}")
    return 0


def _argv_of(args: argparse.Namespace) -> list[str]:
    """The command line in one canonical order (without --out and options at their defaults)."""
    out = [args.scenario, "--data", str(args.data)]
    for flag, items in (("--set", overrides_of(args)), ("--estimate", args.estimate), ("--start", args.start),
                        ("--drive", args.drive), ("--match", args.match), ("--noise", args.noise)):
        for item in items:
            out += [flag, item]
    for key, default in {"max_evals": 400, "diff_step": 1e-3, "engine": "c"}.items():
        if getattr(args, key) != default:
            out += [f"--{key.replace('_', '-')}", str(getattr(args, key))]
    return out
