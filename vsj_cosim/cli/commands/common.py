"""Helpers shared by the subcommands: locating and loading a scenario (.toml or .ssp)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ...errors import ScenarioError
from ...resources import shipped_scenario_names, shipped_scenarios

if TYPE_CHECKING:
    from ...system.scenario import Scenario



class AlgorithmNames:
    """--algorithm's choices: the registry of vsj_cosim.master.algorithms, read only when argparse checks a value
    or prints them (`vsj-cosim --help` and `list` load no simulation code)."""

    @staticmethod
    def _names() -> tuple[str, ...]:
        from ...master.algorithms import names  # noqa: PLC0415

        return names()

    def __contains__(self, value: object) -> bool:
        return value in self._names()

    def __iter__(self):
        return iter(self._names())

def fail(message: str) -> int:
    """A usage error: one line on stderr, exit status 2."""
    print(f"vsj-cosim: error: {message}", file=sys.stderr)
    return 2


def scenarios_dir() -> Path:
    return shipped_scenarios()


def shipped_names() -> list[str]:
    """The shipped scenarios by the names `run` accepts: paper_sine, robustness/mismatch_sine, ..."""
    return shipped_scenario_names()


def locate(text: str) -> Path:
    """A path, or the bare name of a shipped scenario (vsj_cosim.api.loading.locate)."""
    from ...api.loading import locate as find  # noqa: PLC0415

    return find(text)


def load(text: str, overrides: list[str] | None = None, inputs: Path | None = None, quiet: bool = False,
         allow_large: bool = False) -> Scenario:
    """The checked scenario, its size included (vsj_cosim.system.limits; `allow_large` lifts the limits)."""
    from ...system.limits import check_limits  # noqa: PLC0415
    from ..overrides import blame_override  # noqa: PLC0415

    sc = _load(text, overrides, inputs, quiet)
    try:
        check_limits(sc, allow_large)
    except ScenarioError as exc:  # the estimate of a run that --stop-time/--step made large: that option's fault
        blamed = blame_override(exc, list(overrides or []))  # (issue 25: the file's experiment.step was blamed)
        if blamed is exc:
            raise
        raise ScenarioError(None, blamed.key, exc.message) from None
    return sc


def _load(text: str, overrides: list[str] | None, inputs: Path | None, quiet: bool) -> Scenario:
    from ...api.loading import load_source  # noqa: PLC0415 - imported on use: `--help` and `list` stay light
    from ..overrides import blame_override  # noqa: PLC0415

    return load_source(text, overrides, inputs, quiet, on_override_error=blame_override)


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="INST.VAR=VALUE",
                   help="override a parameter or input start value (repeatable), e.g. --set plant.tau_L=1.5")
    p.add_argument("--stop-time", type=float, metavar="T", help="override experiment.stop_time [s]")
    p.add_argument("--step", type=float, metavar="H", help="override the communication step experiment.step [s]")
    p.add_argument("--algorithm", choices=AlgorithmNames(), metavar="NAME",  # metavar: argparse lists no choices
                   help="override experiment.algorithm: %(choices)s")
    p.add_argument("--allow-large", action="store_true",
                   help="run a scenario whose estimated memory, disk or number of sweep combinations is above "
                        "the limits (docs/reliability.md); without it such a scenario is refused before it runs")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bars, NOTE paragraphs or timing lines (the metrics, the files written and the "
                        "errors are still printed)")


def add_quiet_option(p: argparse.ArgumentParser) -> None:
    """-q/--quiet, unless the shared options already define it."""
    try:
        p.add_argument("-q", "--quiet", action="store_true",
                       help="print no header, notes or progress: only the results and errors")
    except argparse.ArgumentError:
        pass


def overrides_of(args: argparse.Namespace) -> list[str]:
    out = list(args.overrides)
    if args.stop_time is not None:
        out.append(f"experiment.stop_time={args.stop_time!r}")
    if args.step is not None:
        out.append(f"experiment.step={args.step!r}")
    if args.algorithm is not None:
        out.append(f'experiment.algorithm="{args.algorithm}"')
    return out
