"""Finding and loading a scenario for a run: a shipped scenario by name, a scenario file (.toml), an SSP
(.ssp), one FMU (.fmu, its DefaultExperiment), or a scenario built in code (a dict laid out as the TOML file).
Our FMUs a scenario names are built first (the explicit, incremental build step: parsing never builds).
`vsj-cosim run`, `validate`, `compare`, ... load through here (vsj_cosim.cli.commands.common)."""
from __future__ import annotations

import copy
import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..errors import ScenarioError
from ..resources import shipped_scenario_names, shipped_scenarios
if TYPE_CHECKING:
    from ..system.scenario import Scenario

OnOverrideError = Callable[[ScenarioError, list[str]], ScenarioError]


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
    names = shipped_scenario_names()
    if p.suffix not in (".toml", ".ssp", ".fmu") and text in names:  # robustness/mismatch_sine too
        return shipped_scenarios() / f"{text}.toml"
    import difflib  # noqa: PLC0415
    stem = p.with_suffix("").as_posix() if p.suffix == ".toml" else text
    close = difflib.get_close_matches(stem.removeprefix("scenarios/"), names, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(close)}?" if close else f" (shipped scenarios: {', '.join(names)})"
    kind = "file" if p.suffix in (".toml", ".ssp", ".fmu") else "file, nor a shipped scenario"
    raise ScenarioError(None, "", f"{text}: no such scenario {kind}{hint} (vsj-cosim list shows them)")


def load_source(text: str, overrides: list[str] | None = None, inputs: Path | None = None, quiet: bool = True,
                on_override_error: OnOverrideError | None = None) -> Scenario:
    """The checked scenario `text` names (locate), with `overrides` ("inst.var=value", "experiment.key=value",
    as `--set`) applied. inputs: an input table for a single .fmu. quiet: no progress bar while our FMUs build.
    on_override_error(exc, overrides): rewords a scenario file's error that an override caused (the CLI names
    the option that set it)."""
    from ..system.scenario import (load_scenario, override_scenario, own_fmu_builds,  # noqa: PLC0415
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
    _build_own(own_fmu_builds(path), quiet)
    try:
        return load_scenario(path, overrides)
    except ScenarioError as exc:
        if on_override_error is None:
            raise
        raise on_override_error(exc, overrides) from None


def load_table(data: dict, overrides: list[str] | None = None, base_dir: Path | str | None = None,
               quiet: bool = True) -> Scenario:
    """A scenario built in code: `data` is the scenario file's table as tomllib would read it ({"name": ...,
    "experiment": {...}, "instances": {...}, "connections": [...], ...}, docs/scenarios.md). Relative FMU and
    input paths are taken from `base_dir` (default: the working directory); errors name "<in code>" as the file."""
    from ..system.scenario import apply_overrides, fmu_builds_of, validate  # noqa: PLC0415

    if not isinstance(data, dict):
        raise ScenarioError(None, "", f"a scenario built in code is a dict (the scenario file's table), got "
                            f"{type(data).__name__}")
    path = Path(base_dir if base_dir is not None else ".").resolve() / "<in code>"
    table = copy.deepcopy(data)  # overrides and validation must not change the caller's dict
    table.setdefault("name", "in_code")
    _build_own(fmu_builds_of(table.get("instances")), quiet)
    apply_overrides(table, list(overrides or []), path)
    return validate(table, path)


def _build_own(builds: dict[int, list[str]], quiet: bool) -> None:
    """Our FMUs `builds` names (FMI version -> names), built where they are not up to date."""
    from ..fmi import fmus  # noqa: PLC0415
    from ..output.progress import Progress  # noqa: PLC0415

    with Progress("building FMUs", total=sum(len(set(n)) for n in builds.values()), unit="FMU", quiet=quiet) as bar:
        for version, names in builds.items():
            fmus.ensure_built(names, log=lambda _msg: bar.advance(), fmi_version=version)
