"""vsj-cosim build: build the FMUs from fmu_src/ (via build_fmu.py)."""
from __future__ import annotations

import argparse
import sys

from .. import fmubuild, fmus


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="build the FMUs under fmu_src/ into build/fmus/",
                       description="Build the FMI 2.0 co-simulation FMUs with the C compiler (incremental).")
    p.add_argument("names", nargs="*", help=f"FMUs to build (default all: {', '.join(fmus.own_fmu_names())})")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="2 (default) or 3: FMI 3.0 co-simulation FMUs into the cache's fmus/fmi3")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    unknown = [n for n in args.names if n not in fmus.own_fmu_names()]
    if unknown:
        print(f"vsj-cosim: error: unknown FMU(s) {', '.join(unknown)}; available: "
              f"{', '.join(fmus.own_fmu_names())}", file=sys.stderr)
        return 2
    if args.fmi_version == 3:  # the same sources through fmubuild's FMI 3.0 layer
        try:
            fmubuild.build_all(args.names or None, force=args.force, fmi_version=3)
        except fmubuild.BuildError as exc:
            raise fmus.BuildFailed(str(exc)) from None
        return 0
    fmus.build(args.names or None, force=args.force)  # BuildFailed -> exit 1 with the compiler output (cli)
    return 0
