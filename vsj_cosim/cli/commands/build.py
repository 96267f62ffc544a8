"""vsj-cosim build: build the FMUs from fmu_src/ into the per-user cache (vsj_cosim.fmubuild)."""
from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="build the FMUs under fmu_src/ into the per-user cache",
                       description="Build the FMI 2.0 (or 3.0) co-simulation FMUs with the C compiler (incremental).")
    p.add_argument("names", nargs="*", help="FMUs to build (default: every folder of fmu_src/ with a model.toml)")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="2 (default) or 3: FMI 3.0 co-simulation FMUs into the cache's fmus/fmi3")
    p.add_argument("--docs", nargs="?", const="", default=None, metavar="DIR",
                   help="instead of building, write docs/fmus/<Name>.md (every variable of each model.toml) into "
                        "DIR (default: docs/fmus of the checkout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    from ...fmi import fmus  # noqa: PLC0415
    unknown = [n for n in args.names if n not in fmus.own_fmu_names()]
    if unknown:
        print(f"vsj-cosim: error: unknown FMU(s) {', '.join(unknown)}; available: "
              f"{', '.join(fmus.own_fmu_names())}", file=sys.stderr)
        return 2
    if args.docs is not None:
        from pathlib import Path  # noqa: PLC0415
        from ...fmubuild.builder import default_docs_dir, write_docs  # noqa: PLC0415
        return write_docs(Path(args.docs) if args.docs else default_docs_dir(), args.names, "vsj-cosim build")
    # BuildFailed -> exit 1 with the compiler output (cli)
    fmus.build(args.names or None, force=args.force, fmi_version=args.fmi_version)
    return 0
