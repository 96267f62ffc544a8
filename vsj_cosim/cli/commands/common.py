"""Helpers shared by the subcommands: locating and loading a scenario (.toml or .ssp)."""
from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import TYPE_CHECKING

from ...resources import shipped_scenarios
from ...errors import ScenarioError

if TYPE_CHECKING:
    from ...system.scenario import Scenario


def scenarios_dir() -> Path:
    return shipped_scenarios()


def locate(text: str) -> Path:
    """A path, or the bare name of a shipped scenario ("paper_sine" -> scenarios/paper_sine.toml)."""
    p = Path(text)
    if p.exists() or p.suffix in (".toml", ".ssp") or "/" in text:
        return p
    shipped = scenarios_dir() / f"{text}.toml"
    return shipped if shipped.is_file() else p


def load(text: str, overrides: list[str] | None = None, quiet: bool = False) -> Scenario:
    from ...fmi import fmus  # noqa: PLC0415 - imported on use: `vsj-cosim --help` and `list` stay light
    from ...output.progress import Progress  # noqa: PLC0415
    from ...system.scenario import load_scenario, override_scenario, own_fmus_of  # noqa: PLC0415

    path = locate(text)
    overrides = list(overrides or [])
    if path.suffix == ".ssp":
        try:
            ssp = importlib.import_module("vsj_cosim.interop.ssp")
        except ModuleNotFoundError as exc:
            if exc.name != "vsj_cosim.interop.ssp":
                raise
            raise ScenarioError(path, "", "reading .ssp files needs vsj_cosim.interop.ssp, which is not installed") from None
        if not path.is_file():
            raise ScenarioError(path, "", "no such SSP file")
        return override_scenario(ssp.load_ssp(path.resolve()), overrides)
    names = sorted(set(own_fmus_of(path)))
    with Progress("building FMUs", total=len(names), unit="FMU", quiet=quiet) as bar:
        fmus.ensure_built(names, log=lambda _msg: bar.advance())  # the explicit step: loading never builds
    return load_scenario(path, overrides)


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="INST.VAR=VALUE",
                   help="override a parameter or input start value (repeatable), e.g. --set plant.tau_L=1.5")
    p.add_argument("--stop-time", type=float, metavar="T", help="override experiment.stop_time [s]")
    p.add_argument("--step", type=float, metavar="H", help="override the communication step experiment.step [s]")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], help="override experiment.algorithm")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bars and no NOTE paragraphs (results, metrics and errors are still printed)")


def overrides_of(args: argparse.Namespace) -> list[str]:
    out = list(args.overrides)
    if args.stop_time is not None:
        out.append(f"experiment.stop_time={args.stop_time!r}")
    if args.step is not None:
        out.append(f"experiment.step={args.step!r}")
    if args.algorithm is not None:
        out.append(f'experiment.algorithm="{args.algorithm}"')
    return out
