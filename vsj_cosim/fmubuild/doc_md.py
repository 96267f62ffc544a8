"""docs/fmus/<Name>.md: every variable of an FMU's model.toml (causality, type, unit, default, range or items,
description) as Markdown, for users of the FMU outside vsj-cosim. Generated, never edited by hand:
`python build_fmu.py --docs` (or `vsj-cosim build --docs`) rewrites them and tests/cli/test_fmu_docs.py fails
when a committed page differs from its model.toml."""
from __future__ import annotations

from pathlib import Path

from .spec import Model, Variable
from .xml_fmi2 import xml_number

SECTIONS = [("input", "Inputs"), ("output", "Outputs"), ("parameter", "Parameters"),
            ("calculatedParameter", "Calculated parameters"), ("local", "Local variables")]


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _num(value: float | int | bool, typ: str) -> str:
    """The shortest text that reads back as the same value (1e+12, not 1000000000000.0)."""
    if typ != "Real":
        return xml_number(value, typ)
    short = f"{float(value):g}"
    return short if float(short) == float(value) else repr(float(value))


def _default(v: Variable) -> str:
    if v.start is None:
        return "(calculated)"
    if v.enum:
        return f"`{next(i.name for i in v.enum.items if i.value == v.start)}` ({v.start})"
    return f"`{_num(v.start, v.type)}`"


def _range(v: Variable) -> str:
    if v.enum:
        return ", ".join(f"{i.value} = `{i.name}`" for i in v.enum.items)
    if v.min is None and v.max is None:
        return ""
    lo = _num(v.min, v.type) if v.min is not None else "-inf"
    hi = _num(v.max, v.type) if v.max is not None else "inf"
    return f"[{lo}, {hi}]"


def _interfaces(model: Model) -> str:
    if not model.model_exchange:
        return "FMI 2.0 co-simulation FMU"
    if model.states:
        me = (f"{len(model.states)} continuous states, the variables with a `der(...)`, and "
              f"{len(model.event_indicators)} event indicators, the `event.*` variables")
    else:
        me = "no continuous states, every discontinuity a time event"
    return ("FMI 2.0 (and 3.0: `--fmi-version 3`) FMU with Model Exchange and Co-Simulation in one archive (Model "
            f"Exchange: {me})")


def generate_markdown(model: Model) -> str:
    lines = [f"# {model.name} {model.version}", "",
             "<!-- Generated from fmu_src/%s/model.toml by vsj_cosim/fmubuild/doc_md.py "
             "(python build_fmu.py --docs): do not edit. -->" % model.name, "",
             _cell(model.description), "",
             _interfaces(model) +
             " built by this project (`vsj-cosim build`; `python build_fmu.py`). Values are "
             "SI; the display unit, where there is one, is given after the unit. The paper's symbols are in "
             "[brackets]; the equations and the paper's errata are in docs/model.md. Using the FMU on its own in "
             "fmpy, ECOS or libcosim: docs/interop.md.", ""]
    ex = model.experiment
    if ex:
        lines += ["Default experiment: " + ", ".join(f"{k} = {ex[k]}" for k in sorted(ex)), ""]
    for causality, title in SECTIONS:
        rows = [v for v in model.variables if v.causality == causality]
        if not rows:
            continue
        lines += [f"## {title} ({len(rows)})", "",
                  "| name | causality | type | unit | default | range or items | description |",
                  "|---|---|---|---|---|---|---|"]
        for v in rows:
            unit = (v.unit or "") + (f" (display {v.display_unit})" if v.display_unit else "")
            typ = f"Enumeration `{v.enum.name}`" if v.enum else v.type
            lines.append(f"| `{v.name}` | {causality} ({v.variability}) | {typ} | {_cell(unit)} | {_default(v)} | "
                         f"{_range(v)} | {_cell(v.description)} |")
        lines.append("")
    if model.types:
        lines += ["## Enumeration types", ""]
        for t in model.types:
            lines.append(f"- `{t.name}`: {_cell(t.description)}")
            lines += [f"  - {i.value} = `{i.name}`: {_cell(i.description)}" +
                      (f" (needs {', '.join(f'`{n}`' for n in i.needs)} connected)" if i.needs else "")
                      for i in t.items]
        lines.append("")
    return "\n".join(lines)


def write_docs(models: list[Model], folder: Path) -> list[Path]:
    """One page per model into `folder`; returns the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for model in models:
        path = folder / f"{model.name}.md"
        path.write_text(generate_markdown(model), encoding="utf-8")
        out.append(path)
    return out
