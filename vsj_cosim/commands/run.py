"""vsj-cosim run SCENARIO: build missing FMUs, run, write results/metrics/plots into the output folder."""
from __future__ import annotations

from pathlib import Path

from ..runner import execute
from .common import add_scenario_options, load, overrides_of


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run a scenario (.toml or .ssp) and write results, metrics and plots",
                       description="Run a scenario and write results.csv (units in the header), metrics.json, "
                                   "PNG plots and scenario.resolved.toml into the output folder. A sweep runs "
                                   "every combination in parallel, one sub-folder each, plus a summary.")
    p.add_argument("scenario", help="scenario file, or the name of a shipped one (see vsj-cosim list)")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default results/<scenario name>/)")
    add_scenario_options(p)
    p.add_argument("--no-plot", action="store_true", help="do not write PNG plots")
    p.add_argument("--jobs", type=int, metavar="N", help="parallel workers for a sweep (default: all cores)")
    p.set_defaults(func=run)


def run(args) -> int:
    sc = load(args.scenario, overrides_of(args))
    out = args.out or Path("results") / sc.name
    return execute(sc, out, make_plots=not args.no_plot, jobs=args.jobs)
