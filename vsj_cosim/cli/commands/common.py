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


def shipped_names() -> list[str]:
    """The shipped scenarios by the names `run` accepts: paper_sine, robustness/mismatch_sine, ..."""
    root = scenarios_dir()
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.toml"))


def locate(text: str) -> Path:
    """A path, or the bare name of a shipped scenario ("paper_sine" -> scenarios/paper_sine.toml).
    Neither: ScenarioError with the closest shipped names ("did you mean paper_sine?")."""
    p = Path(text)
    if "\0" in text:
        raise ScenarioError(None, "", f"{text!r}: a path may not contain a NUL character")
    try:
        exists = p.exists()
    except OSError as exc:  # e.g. a name too long for the file system
        raise ScenarioError(None, "", f"{text[:80]}: {exc.strerror}") from None
    if exists:
        return p
    names = shipped_names()
    if p.suffix not in (".toml", ".ssp", ".fmu") and text in names:  # robustness/mismatch_sine too
        return scenarios_dir() / f"{text}.toml"
    import difflib  # noqa: PLC0415
    stem = p.with_suffix("").as_posix() if p.suffix == ".toml" else text
    close = difflib.get_close_matches(stem.removeprefix("scenarios/"), names, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(close)}?" if close else f" (shipped scenarios: {', '.join(names)})"
    kind = "file" if p.suffix in (".toml", ".ssp", ".fmu") else "file, nor a shipped scenario"
    raise ScenarioError(None, "", f"{text}: no such scenario {kind}{hint} (vsj-cosim list shows them)")


def load(text: str, overrides: list[str] | None = None, inputs: Path | None = None, quiet: bool = False,
         allow_large: bool = False) -> Scenario:
    """The checked scenario, its size included (vsj_cosim.system.limits; `allow_large` lifts the limits)."""
    from ...system.limits import check_limits  # noqa: PLC0415
    sc = _load(text, overrides, inputs, quiet)
    check_limits(sc, allow_large)
    return sc


def _load(text: str, overrides: list[str] | None, inputs: Path | None, quiet: bool) -> Scenario:
    from ...fmi import fmus  # noqa: PLC0415 - imported on use: `vsj-cosim --help` and `list` stay light
    from ...output.progress import Progress  # noqa: PLC0415
    from ...system.scenario import (load_scenario, override_scenario, own_fmu_builds,  # noqa: PLC0415
                                    single_fmu_scenario)

    path = locate(text)
    overrides = list(overrides or [])
    if path.suffix == ".fmu":  # one FMU, no scenario file: its DefaultExperiment (`vsj-cosim run X.fmu`)
        return single_fmu_scenario(path, overrides, inputs)
    if inputs is not None:
        raise ScenarioError(path, "--inputs", "--inputs applies to `vsj-cosim run X.fmu`; in a scenario file, "
                            "give `inputs = \"file.csv\"` in the instance's table")
    if path.suffix == ".ssp":
        try:
            ssp = importlib.import_module("vsj_cosim.interop.ssp")
        except ModuleNotFoundError as exc:
            if exc.name != "vsj_cosim.interop.ssp":
                raise
            raise ScenarioError(path, "", "reading .ssp files needs vsj_cosim.interop.ssp, which is not installed") from None
        if not path.is_file():
            raise ScenarioError(path, "", "no such SSP file")
        return override_scenario(ssp.load_ssp(path.resolve()), overrides)  # names the override itself
    builds = own_fmu_builds(path)  # the explicit, incremental build step: loading never builds
    with Progress("building FMUs", total=sum(len(set(n)) for n in builds.values()), unit="FMU", quiet=quiet) as bar:
        for version, names in builds.items():
            fmus.ensure_built(names, log=lambda _msg: bar.advance(), fmi_version=version)
    try:
        return load_scenario(path, overrides)
    except ScenarioError as exc:
        from ..overrides import blame_override  # noqa: PLC0415
        raise blame_override(exc, overrides) from None


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="INST.VAR=VALUE",
                   help="override a parameter or input start value (repeatable), e.g. --set plant.tau_L=1.5")
    p.add_argument("--stop-time", type=float, metavar="T", help="override experiment.stop_time [s]")
    p.add_argument("--step", type=float, metavar="H", help="override the communication step experiment.step [s]")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], help="override experiment.algorithm")
    p.add_argument("--allow-large", action="store_true",
                   help="run a scenario whose estimated memory, disk or number of sweep combinations is above "
                        "the limits (docs/reliability.md); without it such a scenario is refused before it runs")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bars and no NOTE paragraphs (results, metrics and errors are still printed)")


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
