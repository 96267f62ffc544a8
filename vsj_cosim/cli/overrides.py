"""Command-line overrides (--set, --stop-time, --step, --algorithm) as the user sees them: the folder a run with
overrides goes to, the header line giving each overridden value beside the file's, and errors in an
override's value reported against the override rather than the file."""
from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path

from ..errors import ScenarioError


def _parse(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def normalized(overrides: list[str]) -> dict[str, object]:
    """key -> value, the last one winning (as they are applied); `--stop-time 4` and `--set
    experiment.stop_time=4` are the same override."""
    out: dict[str, object] = {}
    for item in overrides:
        key, _sep, text = item.partition("=")
        value = _parse(text.strip())
        if isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        out.pop(key.strip(), None)
        out[key.strip()] = value
    return out


def folder_suffix(overrides: list[str]) -> str:
    """8 hex digits naming a set of overrides (order-independent): results/<name>-<suffix>/."""
    canonical = json.dumps(sorted((k, repr(v)) for k, v in normalized(overrides).items()))
    return hashlib.sha256(canonical.encode()).hexdigest()[:8]


def default_out(name: str, overrides: list[str], needed: frozenset[str] | set[str] = frozenset()) -> tuple[Path, str]:
    """results/<name>/ without overrides, results/<name>-<hash>/ with them; and the line that says so.
    `needed`: keys whose override the run cannot do without (a stop time or step an FMU run alone does not
    declare): they define the run rather than change it, so they do not name a folder of their own."""
    base = Path("results") / name
    keys = [item.partition("=")[0].strip() for item in overrides]
    changing = [item for item, key in zip(overrides, keys) if key not in needed]
    given = sorted({key for key in keys if key in needed})
    if not changing:
        return base, (f"{base}/ ({', '.join(given)} given where the FMU's DefaultExperiment declares none)"
                      if given else "")
    out = base.with_name(f"{name}-{folder_suffix(changing)}")
    return out, f"{out}/ (its own folder, named by the overrides; the file's values go to {base}/)"


# An FMU run alone (`vsj-cosim run X.fmu`) takes these experiment keys from its DefaultExperiment attributes.
DEFAULT_EXPERIMENT_KEYS = {"experiment.stop_time": "stopTime", "experiment.step": "stepSize"}


def needed_by_fmu(fmu: Path) -> frozenset[str]:
    """The experiment keys an FMU run alone must be given because its DefaultExperiment lacks them."""
    from ..fmi import fmus  # noqa: PLC0415 - fmpy only when an FMU is run

    de = fmus.model_description(fmu).defaultExperiment
    return frozenset(key for key, attr in DEFAULT_EXPERIMENT_KEYS.items()
                     if de is None or getattr(de, attr, None) is None)


def _file_value(data: dict, key: str, variables: dict | None) -> str:
    head, _dot, name = key.partition(".")
    try:
        table = data.get("experiment") if head == "experiment" else data["instances"][head].get("parameters")
    except (KeyError, TypeError, AttributeError):
        table = None
    if isinstance(table, dict) and name in table:
        return f"file: {table[name]!r}"
    start = getattr((variables or {}).get(head, {}).get(name), "start", None)
    return f"FMU start value {start!r}" if start is not None else "not in the file"


def describe(overrides: list[str], path: Path | None, variables: dict | None = None) -> list[str]:
    """`key = value (file: old)` per override; `old` from the scenario file, else the FMU's start value."""
    data: dict = {}
    if path is not None and Path(path).suffix == ".toml":
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            data = {}
    if not data:  # an .ssp (or an unreadable file): the values it binds are not looked up here
        return [f"{key} = {value!r}" for key, value in normalized(overrides).items()]
    return [f"{key} = {value!r} ({_file_value(data, key, variables)})" for key, value in normalized(overrides).items()]


TIME_KEYS = ("experiment.start_time", "experiment.stop_time", "experiment.step")


def blame_override(exc: ScenarioError, overrides: list[str]) -> ScenarioError:
    """A validation error on a key that an override set is reported against that override: `--set
    plant.tau_L=abc: expected a number ...`, not as if the file said so."""
    key = exc.key or ""
    blamed = []
    for item in overrides:
        okey = item.partition("=")[0].strip()
        head, _dot, name = okey.partition(".")
        quoted = f'"{name}"' if "." in name else name
        target = f"experiment.{name}" if head == "experiment" else f"instances.{head}.parameters.{quoted}"
        time_grid = key in TIME_KEYS and okey in TIME_KEYS  # the grid's checks name one key for all three
        if key in (target, f"--set {okey}") or key.startswith((target + ".", target + "[")) or time_grid:
            blamed.append(_option_of(item))
    if not blamed:
        return exc
    detail = exc.message if key.startswith("--set ") else f"{key}: {exc.message}"  # the key it would set
    return ScenarioError(None, ", ".join(dict.fromkeys(blamed)), detail)


def _option_of(item: str) -> str:
    """experiment.stop_time=4.0 came from --stop-time 4.0 or --set experiment.stop_time=4.0: name both."""
    key, _sep, value = item.partition("=")
    flag = {"experiment.stop_time": "--stop-time", "experiment.step": "--step",
            "experiment.algorithm": "--algorithm"}.get(key)
    return f"{flag} {value} (--set {item})" if flag else f"--set {item}"
