"""vsj-cosim info FMU: what an FMU declares (any FMU, FMI 1.0/2.0/3.0, or one of ours by name): its variables
with causality, variability, type, unit, start, min/max and description; DefaultExperiment; interfaces and
capabilities; FMI version and generation tool. --json for machines."""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ...errors import ScenarioError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="show what an FMU declares: variables, units, DefaultExperiment, capabilities",
                       description="Print an FMU's model description: FMI version, generation tool, interfaces "
                                   "(CoSimulation / ModelExchange) with their capability flags, DefaultExperiment, "
                                   "and every variable with causality, variability, type, unit (and display "
                                   "unit), start, min/max and description. Any FMI 1.0, 2.0 or 3.0 FMU, or one "
                                   "of ours by name (VSJPlant, VSJStiffnessController, VSJSignal; built first).")
    p.add_argument("fmu", help="an .fmu file, or the name of one of our FMUs (e.g. VSJPlant)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="with one of our FMU names: the FMI 2.0 (default) or 3.0 build")
    p.add_argument("--json", action="store_true", help="print the description as one JSON object")
    p.add_argument("--path", action="store_true",
                   help="print only the FMU file's path (for one of ours: where the build is, e.g. to copy it)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ...fmi.describe import describe  # noqa: PLC0415 - fmpy only when used
    path = _locate(args.fmu, args.fmi_version)
    if args.path:
        print(path.resolve())
        return 0
    data = describe(path)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        for line in text_lines(data):
            print(line)
    return 0


def _locate(text: str, fmi_version: int) -> Path:
    """A path to an .fmu, or our FMU's name (built into the cache if it is not up to date)."""
    from ...fmi import fmus  # noqa: PLC0415
    path = Path(text)
    if path.is_file():
        return path
    names = fmus.own_fmu_names()
    if text in names:
        fmus.ensure_built([text], fmi_version=fmi_version)
        return fmus.own_fmu_path(text, fmi_version)
    if path.suffix == ".fmu" or "/" in text:
        raise ScenarioError(path, "", "no such FMU file")
    raise ScenarioError(None, "", f"{text}: neither an .fmu file nor one of our FMUs ({', '.join(names)})")


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _unit(v: dict[str, Any]) -> str:
    unit = v.get("unit") or ""
    display = v.get("displayUnit") or ""
    return f"{unit} [{display}]" if display and display != unit else unit or "-"


def text_lines(data: dict[str, Any]) -> list[str]:
    """The description as the terminal shows it: a header block, then one table row per variable."""
    lines = [f"{Path(data['file']).name}: FMI {data['fmiVersion']}, model {data['modelName']}",
             f"  file: {Path(data['file']).resolve()}"]
    for label, key in (("description", "description"), ("generation tool", "generationTool"),
                       ("generated", "generationDateAndTime"), ("author", "author"), ("version", "version"),
                       ("license", "license"), ("guid / instantiation token", "guid")):
        if data.get(key):
            lines.append(f"  {label}: {data[key]}")
    for name, flags in data["interfaces"].items():
        lines.append(f"  interface {name} (modelIdentifier {flags.get('modelIdentifier')}):")
        rest = [f"{k} = {_fmt(v)}" for k, v in flags.items() if k != "modelIdentifier"]
        lines += [f"    {item}" for item in rest] or ["    (no capability flags declared)"]
    if not data["interfaces"]:
        lines.append("  interfaces: none declared")
    de = data["defaultExperiment"]
    if de is None:
        lines.append("  DefaultExperiment: none (a run needs --stop-time and --step)")
    else:
        lines.append("  DefaultExperiment: " + ", ".join(
            f"{k} = {_fmt(de[k])}" + (" s" if k != "tolerance" and de[k] is not None else "")
            for k in ("startTime", "stopTime", "stepSize", "tolerance")))
    if data["logCategories"]:
        lines.append(f"  log categories: {', '.join(data['logCategories'])}")
    units = [f"{u} (display: {', '.join(d['name'] for d in info['display'])})" if info["display"] else u
             for u, info in data["units"].items()]
    if units:
        lines.append(f"  unit definitions: {'; '.join(units)}")
    rows = [("name", "causality", "variability", "type", "unit", "start", "min", "max", "description")]
    for v in data["variables"]:
        typ = v["type"] + (f" ({v['declaredType']})" if v.get("declaredType") else "")
        start = _fmt(v["start"])
        if v.get("items"):
            by_value = {value: name for name, value in v["items"].items()}
            try:
                start = f"{start} ({by_value[int(v['start'])]})" if v["start"] is not None else start
            except (KeyError, ValueError):
                pass
        rows.append((v["name"], _fmt(v["causality"]), _fmt(v["variability"]), typ, _unit(v), start,
                     _fmt(v["min"]), _fmt(v["max"]), v["description"]))
    lines.append(f"variables ({len(data['variables'])}; unit [display unit]):")
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for row in rows:
        lines.append(("  " + "  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[-1]).rstrip())
    for v in data["variables"]:
        if v.get("items"):
            items = ", ".join(f"{name} = {value}" for name, value in v["items"].items())
            lines.append(f"  {v['name']}: {items}")
    return lines
