"""vsj-cosim run SCENARIO: build missing FMUs, run, write results/metrics/plots into the output folder."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...master import BACKENDS
from .common import add_quiet_option, add_scenario_options, load, overrides_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run a scenario (.toml or .ssp) and write results, metrics and plots",
                       description="Run a scenario and write results.csv (units in the header), metrics.json, "
                                   "PNG plots, report.html (the run on one offline page) and scenario.resolved.toml "
                                   "into the output folder. A sweep runs "
                                   "every combination in parallel, one sub-folder each, plus a summary.")
    p.add_argument("scenario", help="scenario file, or the name of a shipped one (see vsj-cosim list), or an .fmu "
                                    "to run alone with its DefaultExperiment (--set var=value, --inputs)")
    p.add_argument("--inputs", type=Path, metavar="CSV",
                   help="with an .fmu: an input table (first column time, then the FMU's inputs by name)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default results/<scenario name>/; with overrides "
                        "results/<scenario name>-<8 hex digits naming the overrides>/). It is replaced as a whole "
                        "once the run has finished, so it always holds one complete set of results")
    add_scenario_options(p)
    add_quiet_option(p)
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG plots nor report.html")
    p.add_argument("--show", action="store_true",
                   help="open report.html in the web browser when the run is done (where a display exists; "
                        "otherwise say where the page is)")
    p.add_argument("--real-time", nargs="?", type=float, const=1.0, metavar="FACTOR",
                   help="pace the stepping against the wall clock (1 = real time, 2 = twice as fast; default 1); "
                        "reports the achieved factor, the worst lag and the steps that overran")
    p.add_argument("--format", dest="formats", action="append", metavar="FORMAT",
                   help="results file format: csv (default; every double exact), mat (MATLAB/Simulink, via "
                        "scipy), parquet (needs pyarrow: pip install 'vsj-cosim[parquet]'); several allowed: "
                        "--format csv,mat or --format csv --format mat")
    p.add_argument("--jobs", type=int, metavar="N", help="parallel workers for a sweep (default: all cores)")
    p.add_argument("--engine", choices=BACKENDS, default="c",
                   help="stepping loop: c = compiled (default; falls back to python, with a notice, if it cannot "
                        "be compiled), python = pure-Python loop for debugging; results are identical")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run a sweep's combinations on the Dask cluster with this scheduler address (e.g. "
                        "tcp://10.0.0.5:8786; needs dask.distributed) instead of local worker processes")
    p.add_argument("--fresh-instances", action="store_true",
                   help="a sweep's workers instantiate every FMU afresh for each combination instead of resetting "
                        "the instance of their previous one (fmi2Reset / fmi3Reset); for FMUs whose reset is "
                        "unreliable (the same as experiment.reuse_instances = false)")
    p.add_argument("--ship-fmus", action="store_true",
                   help="with --scheduler: send the FMU files to the workers (for clusters without a shared "
                        "file system)")
    p.add_argument("--monte-carlo", type=int, metavar="N",
                   help="sample the scenario's [uncertainty] section N times and run every sample (in parallel "
                        "like a sweep: --jobs, --scheduler); writes montecarlo.json (statistics of every metric), "
                        "samples.csv and a histogram per metric, one sub-folder per sample (docs/cli.md)")
    p.add_argument("--seed", type=int, metavar="S",
                   help="with --monte-carlo: the seed of the samples and of the bootstrap (default 0); the same "
                        "seed gives the same samples and results")
    p.add_argument("--isolate", action=argparse.BooleanOptionalAction, default=None,
                   help="run a single run in a child process, so that a crash inside an FMU is reported with the "
                        "instance, the time and the rows so far (default: when a third-party FMU is in the run; "
                        "our own FMUs run in this process)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    from ..runner import execute  # noqa: PLC0415
    from ...study.sweep_dask import DaskNotInstalled, SchedulerUnreachable  # noqa: PLC0415
    if args.jobs is not None and args.jobs < 1:
        print(f"vsj-cosim: error: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    if args.ship_fmus and not args.scheduler:
        print("vsj-cosim: error: --ship-fmus needs --scheduler ADDRESS", file=sys.stderr)
        return 2
    if args.real_time is not None and not args.real_time > 0:
        print(f"vsj-cosim: error: --real-time: the factor must be > 0, got {args.real_time:g}", file=sys.stderr)
        return 2
    from ...output.writers import check_available, parse_formats  # noqa: PLC0415
    try:
        formats = parse_formats(args.formats)
        check_available(formats)  # before the run, not after it
    except (ValueError, ImportError) as exc:
        print(f"vsj-cosim: error: {exc}", file=sys.stderr)
        return 2
    if args.seed is not None and args.monte_carlo is None:
        print("vsj-cosim: error: --seed applies to --monte-carlo N", file=sys.stderr)
        return 2
    if args.monte_carlo is not None and args.monte_carlo < 1:
        print(f"vsj-cosim: error: --monte-carlo must be >= 1, got {args.monte_carlo}", file=sys.stderr)
        return 2
    if args.monte_carlo is not None and args.real_time is not None:
        print("vsj-cosim: error: --real-time paces one run; it does not apply to --monte-carlo", file=sys.stderr)
        return 2
    if args.seed is not None and args.seed < 0:
        print(f"vsj-cosim: error: --seed must be >= 0, got {args.seed}", file=sys.stderr)
        return 2
    from ..overrides import default_out, describe, needed_by_fmu  # noqa: PLC0415
    overrides = overrides_of(args)
    sc = load(args.scenario, overrides, inputs=args.inputs, quiet=args.quiet, allow_large=args.allow_large)
    sc = sc.with_options(real_time=args.real_time,
                         reuse_instances=False if args.fresh_instances else sc.options.reuse_instances)
    if args.show and args.no_plot:
        print("vsj-cosim: error: --show opens report.html, which --no-plot leaves out", file=sys.stderr)
        return 2
    if args.monte_carlo is not None:
        return _monte_carlo(args, sc, overrides, tuple(formats))
    if sc.study.uncertainty and not args.quiet:
        print(f"  note: {sc.name} has an [uncertainty] section; this run uses the nominal values "
              "(--monte-carlo N samples it)")
    # an FMU run alone: a stop time or step its DefaultExperiment lacks defines the run, it changes nothing
    needed = needed_by_fmu(sc.path) if sc.path is not None and Path(sc.path).suffix == ".fmu" else frozenset()
    out, note = (args.out, "") if args.out else default_out(sc.name, overrides, needed)
    try:
        code = execute(sc, out, settings_of(args, formats, describe(overrides, sc.path, sc.system.variables), note))
    except (DaskNotInstalled, SchedulerUnreachable) as exc:
        print(f"vsj-cosim: error: --scheduler: {exc}", file=sys.stderr)
        return 2
    if args.show:
        show(Path(out) / "report.html")
    return code


def settings_of(args: argparse.Namespace, formats, overrides: list[str], out_note: str):
    """The command line's run settings (vsj_cosim.cli.runner.RunSettings): what each run writes, the stepping
    loop, where a sweep runs, the overrides as the header shows them, the note on the output folder."""
    from ..runner import RunSettings  # noqa: PLC0415
    from ...output.run_folder import OutputOptions  # noqa: PLC0415

    return RunSettings(OutputOptions(tuple(formats), not args.no_plot, args.quiet), args.engine, args.jobs,
                       args.scheduler, args.ship_fmus, tuple(overrides or ()), out_note,
                       getattr(args, "isolate", None))


def show(page: Path) -> None:
    """Open the page in the user's browser, where there is a display to show it on; else say where it is."""
    import os  # noqa: PLC0415
    import webbrowser  # noqa: PLC0415

    if not page.is_file():
        print(f"  --show: no {page} to open (the run wrote none)", file=sys.stderr)
        return
    headless = sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if headless or not webbrowser.open(page.resolve().as_uri()):
        print(f"  --show: no display to open it on here; the page is {page.resolve()} (open it in any browser: it "
              "needs no network)", file=sys.stderr)


def _monte_carlo(args: argparse.Namespace, sc, overrides: list[str], formats: tuple[str, ...]) -> int:
    from ..montecarlo import execute_monte_carlo  # noqa: PLC0415
    from ..overrides import default_out, describe  # noqa: PLC0415
    from ...errors import ScenarioError  # noqa: PLC0415
    from ...study.sweep_dask import DaskNotInstalled, SchedulerUnreachable  # noqa: PLC0415
    from ...system.limits import check_limits  # noqa: PLC0415

    if not sc.study.uncertainty:
        raise ScenarioError(sc.path, "uncertainty", "--monte-carlo needs an [uncertainty] section (docs/scenarios.md)")
    if sc.study.sweep:
        raise ScenarioError(sc.path, "sweep", "--monte-carlo samples one scenario: remove the [sweep] or fix its "
                            "values with --set")
    check_limits(sc, args.allow_large, jobs=args.jobs, combinations=args.monte_carlo, where="--monte-carlo")
    out, note = (args.out, "") if args.out else default_out(f"{sc.name}_montecarlo", overrides)
    try:
        code = execute_monte_carlo(sc, out, args.monte_carlo, args.seed or 0,
                                   settings_of(args, formats, describe(overrides, sc.path, sc.system.variables), note))
    except (DaskNotInstalled, SchedulerUnreachable) as exc:
        print(f"vsj-cosim: error: --scheduler: {exc}", file=sys.stderr)
        return 2
    if args.show:  # the set's summary page
        show(Path(out) / "report.html")
    return code
