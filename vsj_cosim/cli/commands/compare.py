"""vsj-cosim compare SCENARIO --tool ecos|libcosim|fmpy-ssp: run the exported SSP in third-party
engines and in our master, print and save the differences, and plot the trajectories overlaid."""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

from ...output.atomic import atomic_open
from ...errors import ScenarioError, SimulationError
from ...interop.tools import ENGINES, EngineError, EngineNotInstalled, get_engine
from .common import add_scenario_options, load, overrides_of

EXIT_DIFFERENCE = 1
EXIT_MISSING_ENGINE = 3


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="run the scenario in ECOS / libcosim / fmpy.ssp and compare with ours",
                       description="Export the scenario as SSP, run it in each named engine and in our master "
                                   "(with the Jacobi algorithm, which all three engines use; a Gauss-Seidel "
                                   "scenario is also compared as it is, marked as a different algorithm), and "
                                   "write compare.md, compare.csv and compare.png into the output folder. "
                                   "Exit status: 0 ok, 1 an engine failed or --rtol was exceeded, 2 bad "
                                   "input, 3 an engine is not installed.")
    p.add_argument("scenario", help="scenario file (.toml or .ssp), or the name of a shipped one")
    p.add_argument("--tool", action="append", metavar="ENGINE", default=None,
                   help=f"engine to run ({', '.join(ENGINES)}); repeatable or comma separated; default all")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default results/<scenario>/compare/)")
    p.add_argument("--rtol", type=float, metavar="R",
                   help="fail (exit 1) if a same-algorithm relative difference exceeds R")
    add_scenario_options(p)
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
    tools = _tools(args.tool)
    sc = load(args.scenario, overrides_of(args))
    out = args.out or Path("results") / sc.name / "compare"
    out.mkdir(parents=True, exist_ok=True)
    ssp = write_ssp(sc, out / f"{sc.name}.ssp")
    print(f"exported {ssp}")
    log = lambda msg: print(msg, file=sys.stderr)  # noqa: E731
    jacobi = copy.copy(sc)
    jacobi.algorithm = "jacobi"
    try:
        references = {"vsj-cosim jacobi": run_scenario(jacobi, log=log)}
        if sc.algorithm != "jacobi":
            references[f"vsj-cosim {sc.algorithm}"] = run_scenario(sc, log=log)
    except SimulationError as exc:
        print(f"vsj-cosim compare: our master failed, nothing to compare: {exc}", file=sys.stderr)
        return EXIT_DIFFERENCE
    jacobi_run = references["vsj-cosim jacobi"]  # every engine is aligned to its grid and plotted over it
    connected_inputs = {c.dst for c in sc.connections}
    comparisons, traces, status = [], {}, 0
    for tool in tools:
        try:
            result = get_engine(tool).run_ssp(ssp, record=list(sc.record), start_time=sc.start_time,
                                              stop_time=sc.stop_time, step=sc.step)
        except EngineNotInstalled as exc:
            print(f"vsj-cosim compare: {exc}", file=sys.stderr)
            status = status or EXIT_MISSING_ENGINE
            continue
        except EngineError as exc:
            print(f"vsj-cosim compare: {tool} failed: {exc}", file=sys.stderr)
            status = EXIT_DIFFERENCE
            continue
        for label, reference_run in references.items():
            comparisons.append(cmp.compare(reference_run.time, reference_run.values, result, t0=sc.start_time,
                                           h=sc.step, connected_inputs=connected_inputs, reference=label,
                                           same_algorithm=label.endswith("jacobi"), variables=list(sc.record)))
        values, _ = cmp.aligned(result, sc.start_time, sc.step, len(jacobi_run.time), connected_inputs)
        traces[f"{tool} ({result.version})"] = (jacobi_run.time, values)
    if not comparisons:
        return status or EXIT_DIFFERENCE
    table = cmp.format_table(comparisons)
    summary = cmp.format_summary(comparisons)
    print(summary)
    with atomic_open(out / "compare.md") as fh:
        fh.write(f"# {sc.name}: cross-tool comparison\n\n{summary}\n\nRelative difference = max |a-b| / "
                 f"peak |a|,|b| per variable (see vsj_cosim/compare.py).\n\n{table}\n")
    cmp.write_csv(comparisons, out / "compare.csv")
    ranked = sorted(sc.record, key=lambda n: -max((r.max_rel for c in comparisons for r in c.rows
                                                   if r.name == n and r.max_rel == r.max_rel), default=0))
    cmp.overlay_plot(jacobi_run.time, jacobi_run.values, "vsj-cosim jacobi", traces, ranked, out / "compare.png",
                     units=jacobi_run.units)
    print(f"wrote {out / 'compare.md'}, {out / 'compare.csv'}, {out / 'compare.png'}")
    if args.rtol is not None:
        worst = max((c.worst_rel for c in comparisons if c.same_algorithm), default=0.0)
        if worst > args.rtol:
            print(f"vsj-cosim compare: largest same-algorithm relative difference {worst:.3e} exceeds "
                  f"--rtol {args.rtol:g}", file=sys.stderr)
            status = EXIT_DIFFERENCE
    return status
