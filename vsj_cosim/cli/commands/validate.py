"""vsj-cosim validate SCENARIO: check a scenario against the FMUs without running it."""
from __future__ import annotations

import argparse
from .common import add_scenario_options, load, overrides_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="check a scenario file without running it (exit status 2 if invalid)",
                       description="Check keys, types, FMUs, variables, value ranges, connections (type and "
                                   "unit) and step sizes. Prints what would run.")
    p.add_argument("scenario", help="scenario file, or the name of a shipped one")
    add_scenario_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    from ...output import report  # noqa: PLC0415
    sc = load(args.scenario, overrides_of(args))
    for line in report.header(sc, len(sc.combinations())):
        print(line)
    print(f"  instances: {', '.join(f'{n} ({i.fmu.name})' for n, i in sc.instances.items())}")
    print(f"  connections: {len(sc.connections)}, recorded variables: {len(sc.record)}, "
          f"metrics: {len(sc.metrics)}, plots: {len(sc.plots)}")
    print(f"{sc.path}: valid")
    return 0
