"""documentation/index.html inside each FMU: the variable table of its model.toml."""
from __future__ import annotations

import html

from .spec import Model
from .xml_fmi2 import xml_number


def _start(v) -> str:
    if v.start is None:
        return ""
    if v.enum:
        return next(i.name for i in v.enum.items if i.value == v.start)
    return xml_number(v.start, v.type)


def generate_documentation(model: Model) -> str:
    rows = []
    for v in model.variables:
        typ = "Integer" if v.enum else v.type
        limits = "" if v.min is None else f"[{xml_number(v.min, typ)}, {xml_number(v.max, typ)}]"
        if v.enum:
            limits = ", ".join(f"{i.value} = {i.name}" for i in v.enum.items)
        rows.append(f"<tr><td><code>{html.escape(v.name)}</code></td><td>{v.causality}</td>"
                    f"<td>{html.escape(v.enum.name if v.enum else v.type)}</td>"
                    f"<td>{html.escape(v.unit or '')}</td><td>{html.escape(_start(v))}</td><td>{limits}</td>"
                    f"<td>{html.escape(v.description)}</td></tr>")
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + model.name + "</title></head><body>\n"
            f"<h1>{model.name} {html.escape(model.version)}</h1>\n<p>{html.escape(model.description)}</p>\n"
            "<p>Part of vsj-cosim. Model equations, errata of the source paper and the interpretation used are "
            "documented in the project's docs/ folder (docs/model.md).</p>\n"
            "<table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n<tr><th>name</th><th>causality</th>"
            "<th>type</th><th>unit</th><th>start</th><th>[min, max] or items</th><th>description</th></tr>\n"
            + "\n".join(rows) + "\n</table>\n</body></html>\n")
