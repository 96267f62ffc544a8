"""The `vsj-cosim` command line. Each subcommand lives in vsj_cosim/cli/commands/<name>.py and exposes
add_parser(subparsers) and run(args) -> int. User errors exit with status 2 and one message, no traceback."""
from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys

from .. import __version__
from ..errors import BuildFailed, ScenarioError

# Modules other contributors add (export_ssp, compare) are registered only if present.
COMMAND_MODULES = ["run", "validate", "list_scenarios", "build", "info", "design", "export_ssp", "compare", "tune", "fit",
                   "freqresp"]
OPTIONAL = {"export_ssp", "compare"}


def _commands():
    out = []
    for name in COMMAND_MODULES:
        try:
            out.append(importlib.import_module(f"vsj_cosim.cli.commands.{name}"))
        except ModuleNotFoundError as exc:
            if name in OPTIONAL and exc.name == f"vsj_cosim.cli.commands.{name}":
                continue
            raise
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vsj-cosim",
        description="Co-simulation of the SCM-VSJ variable stiffness joint: our FMUs (FMI 2.0 or 3.0) and a master "
                    "that runs FMI 1.0, 2.0 and 3.0 co-simulation FMUs, ours or anyone's.",
        epilog="Start with: vsj-cosim list, then vsj-cosim run paper_sine (a shipped scenario by name, from any "
               "folder); vsj-cosim info X.fmu shows what an FMU declares")
    parser.add_argument("--version", action="version", version=f"vsj-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _commands():
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
    except KeyboardInterrupt:  # Ctrl-C while the subcommands are imported: nothing has run yet
        print("vsj-cosim: interrupted", file=sys.stderr)
        return 130
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(f"vsj-cosim: error: {exc}", file=sys.stderr)
        return 2
    except BuildFailed as exc:
        print(f"vsj-cosim: error: building the FMUs failed: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `vsj-cosim list | head`: not an error worth a traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        print("vsj-cosim: interrupted (the output folder was left as it was: results are swapped in only "
              "once complete)", file=sys.stderr)
        return 130


def entry() -> None:
    """The `vsj-cosim` console script: main(), then the exit handlers, then the process ends without
    tearing the interpreter down. After a long run, releasing its millions of objects one by one (the
    record arrays, matplotlib's caches, every module) took 0.2-0.4 s after the last line was printed.
    Every results file is closed and in place by then; the standard streams are flushed here."""
    code = main()
    if "threading" in sys.modules:  # as the interpreter would: wait for the threads that are not daemons
        import threading  # noqa: PLC0415

        for thread in threading.enumerate():
            if thread is not threading.main_thread() and not thread.daemon:
                thread.join()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, ValueError):  # a reader that went away, or a stream already closed
            code = code or 1
    atexit._run_exitfuncs()  # what the interpreter would run at exit (multiprocessing, Dask, tqdm)
    os._exit(code)


if __name__ == "__main__":
    entry()
