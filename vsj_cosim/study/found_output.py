"""What `vsj-cosim fit` and `vsj-cosim tune` write alike (study.fit_output, study.tune_output): the scenario file
with the values they found written in, and a JSON record of the search."""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

import tomli_w

from ..output.atomic import write_text
from ..output.results import _clean
from ..system.scenario import Scenario, apply_overrides


def scenario_with_values(sc: Scenario, values: dict[str, float], overrides: list[str], name: str, tag: str,
                         header: str, note: str) -> tuple[str, str]:
    """(file name, TOML text) of the scenario file as given, with the command's --set overrides, `values`
    ("inst.var" -> value, written with repr: loading the file gives the very floats that were simulated), `tag`
    after its description and `note` last among its notes. Relative FMU and input-table paths are made absolute:
    the file is written elsewhere than the original."""
    data = tomllib.loads(sc.path.read_text(encoding="utf-8"))
    apply_overrides(data, overrides, sc.path)
    data["name"] = name
    data["description"] = f"{data.get('description') or sc.name} {tag}"
    for inst, table in data["instances"].items():
        ref = table.get("fmu", "")
        if ref.endswith(".fmu") and not Path(ref).is_absolute():
            table["fmu"] = str(sc.system.instances[inst].fmu)  # relative to the original file: keep it findable
        if isinstance(table.get("inputs"), str) and not Path(table["inputs"]).is_absolute():
            table["inputs"] = str((sc.path.parent / table["inputs"]).resolve())
    for key, value in values.items():
        inst, var = key.split(".", 1)
        if inst in data["instances"]:
            data["instances"][inst].setdefault("parameters", {})[var] = value
    data["notes"] = list(data.get("notes", [])) + [note]
    ordered = {k: data[k] for k in ("name", "description", "paper", "notes") if k in data}
    ordered.update({k: v for k, v in data.items() if k not in ordered})
    return f"{name}.toml", header + tomli_w.dumps(ordered)


def write_json(path: Path, data: dict) -> None:
    """The record as JSON (NaN and infinities as null, as every JSON file of vsj-cosim)."""
    write_text(path, json.dumps(_clean(data), indent=2) + "\n")
