"""vsj-cosim compare SCENARIO --tool ecos|libcosim|fmpy-ssp: run the exported SSP in third-party
engines and in our master, print and save the differences, and plot the trajectories overlaid."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...errors import ScenarioError, SimulationError
from ...interop.tools import ENGINES, EngineError, EngineNotInstalled, get_engine
from .common import add_quiet_option, add_scenario_options, load, overrides_of
from .export_ssp import chosen_combination

EXIT_DIFFERENCE = 1
EXIT_MISSING_ENGINE = 3
DEFAULT_RTOL = 1e-6


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="run the scenario in ECOS / libcosim / fmpy.ssp and compare with ours",
                       description="Export the scenario as SSP, run it in each named engine and in our master "
                                   "(with the Jacobi algorithm, which all three engines use; a Gauss-Seidel "
                                   "scenario is also compared as it is, marked as a different algorithm), and "
                                   "write compare.md, compare.csv and compare.png into the output folder. "
                                   "Exit status: 0 ok, 1 an engine failed or a same-algorithm difference "
                                   "exceeded --rtol (the first variable and time are named), 2 bad input, 3 an "
                                   "engine is not installed.")
    p.add_argument("scenario", help="scenario file (.toml or .ssp), or the name of a shipped one")
    p.add_argument("--tool", action="append", metavar="ENGINE", default=None,
                   help=f"engine to run ({', '.join(ENGINES)}); repeatable or comma separated; default all")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default results/<scenario>-compare/, replaced as a whole when done)")
    p.add_argument("--rtol", type=float, metavar="R", default=DEFAULT_RTOL,
                   help=f"fail (exit 1) if a same-algorithm relative difference exceeds R (default {DEFAULT_RTOL:g}; "
                        "the engines agree with our master within about 1e-11 on the shipped scenarios)")
    p.add_argument("--combination", type=int, metavar="K",
                   help="for a scenario with a [sweep]: compare its combination K (0-based, as export-ssp); "
                        "required for a sweep")
    add_scenario_options(p)
    add_quiet_option(p)
    p.set_defaults(func=run)


def _tools(arg: list[str] | None) -> list[str]:
    names = [t.strip() for item in (arg or [",".join(ENGINES)]) for t in item.split(",") if t.strip()]
    for n in names:
        if n not in ENGINES:
            raise ScenarioError(None, "--tool", f"unknown engine '{n}' (choose from {', '.join(ENGINES)})")
    return list(dict.fromkeys(names))


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    from ...study import compare as cmp  # noqa: PLC0415
    from ...master.run import run_scenario  # noqa: PLC0415
    from ...interop.ssp import write_ssp  # noqa: PLC0415
    from ...output.resultset import ResultSet  # noqa: PLC0415
    from ..overrides import folder_suffix  # noqa: PLC0415
    tools = _tools(args.tool)
    if args.rtol is not None and not args.rtol >= 0:
        raise ScenarioError(None, "--rtol", f"expected a number >= 0, got {args.rtol}")
    overrides = overrides_of(args)
    sc = load(args.scenario, overrides, allow_large=args.allow_large)
    sc, chosen = chosen_combination(sc, args.combination, str(sc.path))  # a sweep needs --combination K
    default = f"{sc.name}-{folder_suffix(overrides)}" if overrides else sc.name
    rs = ResultSet(args.out or Path("results") / f"{default}-compare")  # checked before anything runs
    try:
        return _compare(args, cmp, run_scenario, write_ssp, rs, sc, chosen, tools)
    finally:
        rs.discard()


def _compare(args, cmp, run_scenario, write_ssp, rs, sc, chosen: str, tools: list[str]) -> int:
    say = (lambda _msg: None) if getattr(args, "quiet", False) else print
    ssp = write_ssp(sc, rs.path(f"{sc.name}.ssp"))
    say(f"exported {rs.shown / ssp.name}" + (f" ({chosen})" if chosen else ""))
    log = lambda msg: print(msg, file=sys.stderr)  # noqa: E731
    jacobi = sc.with_experiment(algorithm="jacobi")
    try:
        references = {"vsj-cosim jacobi": run_scenario(jacobi, log=log)}
        if sc.experiment.algorithm != "jacobi":
            references[f"vsj-cosim {sc.experiment.algorithm}"] = run_scenario(sc, log=log)
    except SimulationError as exc:
        print(f"vsj-cosim compare: our master failed, nothing to compare: {exc}", file=sys.stderr)
        return EXIT_DIFFERENCE
    jacobi_run = references["vsj-cosim jacobi"]  # every engine is aligned to its grid and plotted over it
    connected_inputs = {c.dst for c in sc.system.connections}
    comparisons, traces, status = [], {}, 0
    for tool in tools:
        try:
            result = get_engine(tool).run_ssp(ssp, record=list(sc.experiment.record), start_time=sc.experiment.start_time,
                                              stop_time=sc.experiment.stop_time, step=sc.experiment.step)
        except EngineNotInstalled as exc:
            print(f"vsj-cosim compare: {exc}", file=sys.stderr)
            status = status or EXIT_MISSING_ENGINE
            continue
        except EngineError as exc:
            print(f"vsj-cosim compare: {tool} failed: {exc}", file=sys.stderr)
            status = EXIT_DIFFERENCE
            continue
        for label, reference_run in references.items():
            comparisons.append(cmp.compare(reference_run.time, reference_run.values, result, t0=sc.experiment.start_time,
                                           h=sc.experiment.step, connected_inputs=connected_inputs, reference=label,
                                           same_algorithm=label.endswith("jacobi"), variables=list(sc.experiment.record),
                                           rtol=args.rtol))
        values, _ = cmp.aligned(result, sc.experiment.start_time, sc.experiment.step, len(jacobi_run.time), connected_inputs)
        traces[f"{tool} ({result.version})"] = (jacobi_run.time, values)
    if not comparisons:
        return status or EXIT_DIFFERENCE
    table = cmp.format_table(comparisons)
    summary = cmp.format_summary(comparisons)
    say(summary)
    verdicts = [cmp.verdict(c, args.rtol, sc, jacobi_run.values) for c in comparisons if c.same_algorithm]
    failures = [v for v in verdicts if v]
    with open(rs.path("compare.md"), "w", encoding="utf-8") as fh:
        fh.write(f"# {sc.name}: cross-tool comparison\n\n" + (f"{chosen}\n\n" if chosen else "")
                 + f"{summary}\n\n" + "".join(f"- FAILED: {v}\n" for v in failures)
                 + f"\nRelative difference = max |a-b| / peak |a|,|b| per variable (see vsj_cosim/study/compare.py); "
                 f"--rtol {args.rtol:g}.\n\n{table}\n")
    cmp.write_csv(comparisons, rs.path("compare.csv"))
    ranked = sorted(sc.experiment.record, key=lambda n: -max((r.max_rel for c in comparisons for r in c.rows
                                                   if r.name == n and r.max_rel == r.max_rel), default=0))
    cmp.overlay_plot(jacobi_run.time, jacobi_run.values, "vsj-cosim jacobi", traces, ranked, rs.path("compare.png"),
                     units=jacobi_run.units,
                     title=f"{sc.name}: {', '.join(traces) or 'no engine'} against vsj-cosim (jacobi), the variables "
                           "that differ most; below each, the difference engine - vsj-cosim")
    rs.commit()
    say(f"wrote {rs.shown}/ (complete): compare.md, compare.csv, compare.png, {ssp.name}")
    for v in failures:
        print(f"vsj-cosim compare: {v}", file=sys.stderr)
    if failures:
        status = EXIT_DIFFERENCE
    return status
