"""Small scenario TOML files (and texts) for the tests from Python values, so that a test states only
what its scenario is made of (the file format itself is tested through vsj_cosim.system.scenario)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

Value = float | int | bool | str


def toml_value(value: Value | Sequence[str]) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: the same escapes as JSON for what the tests use
    return "[" + ", ".join(json.dumps(v) for v in value) + "]"


def toml_key(key: str) -> str:
    return key if key.replace("_", "").isalnum() else json.dumps(key)


def scenario_text(experiment: Mapping[str, Value], instances: Mapping[str, tuple[str | Path, Mapping]],
                  connections: Sequence[tuple[str, str]] = (), record: Sequence[str] | None = None,
                  name: str | None = None) -> str:
    """The scenario as TOML text: `instances` maps an instance name to (FMU, parameters), in the order
    they are declared; `connections` are (from, to) pairs of "instance.variable". Tests that add
    sections of their own append them to this text."""
    lines = []
    if name is not None:
        lines.append(f"name = {toml_value(name)}")
    if record is not None:
        lines.append(f"record = {toml_value(record)}")
    lines.append("[experiment]")
    lines += [f"{toml_key(k)} = {toml_value(v)}" for k, v in experiment.items()]
    for inst, (fmu, parameters) in instances.items():
        lines += [f"[instances.{inst}]", f"fmu = {toml_value(str(fmu))}"]
        if parameters:
            lines.append("parameters = { " + ", ".join(f"{toml_key(k)} = {toml_value(v)}"
                                                       for k, v in parameters.items()) + " }")
    for source, target in connections:
        lines += ["[[connections]]", f"from = {toml_value(source)}", f"to = {toml_value(target)}"]
    return "\n".join(lines) + "\n"


def write_scenario(path: Path, experiment: Mapping[str, Value], instances: Mapping[str, tuple[str | Path, Mapping]],
                   connections: Sequence[tuple[str, str]] = (), record: Sequence[str] | None = None,
                   name: str | None = None) -> Path:
    """Write scenario_text(...) to `path`."""
    path.write_text(scenario_text(experiment, instances, connections, record, name))
    return path
