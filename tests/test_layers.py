"""The layer rule of docs/architecture.md, enforced: the table there says which layer each package of
vsj_cosim is in; a module may import its own layer and the layers below, and the imports between modules form
no cycle. Every import counts: at module level, inside functions, under TYPE_CHECKING, and
importlib.import_module with a literal name -- a hidden import is still a dependency."""
from __future__ import annotations

import ast
import re
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "vsj_cosim"
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def layer_table(text: str) -> dict[str, int]:
    """`| 3 | `master` |` rows of the architecture doc's layer table -> {"master": 3, ...}."""
    section = text.split("## The layer rule", 1)[1].split("\n## ", 1)[0]
    table: dict[str, int] = {}
    for line in section.splitlines():
        row = re.match(r"\|\s*(\d+)\s*\|(.*)\|\s*$", line)
        if row:
            for name in re.findall(r"`([A-Za-z_][\w]*)`", row.group(2)):
                assert name not in table, f"{ARCHITECTURE}: {name} is in two layers"
                table[name] = int(row.group(1))
    return table


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def all_modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imported_modules(path: Path, name: str, modules: dict[str, Path]) -> set[str]:
    """The vsj_cosim modules that module `name` (the file `path`) imports. `from pkg import name` is the
    module pkg.name if there is one, else pkg itself."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                out.add(f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules else source)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == \
                "import_module" and node.args and isinstance(node.args[0], ast.Constant):
            out.add(str(node.args[0].value))
    return {m for m in out if m == "vsj_cosim" or m.startswith("vsj_cosim.")}


def layer_of(module: str, table: dict[str, int]) -> int | None:
    """The layer of a module: its first package component below vsj_cosim (`__init__` for the package)."""
    top = module.split(".")[1] if "." in module else "__init__"
    return table.get(top)


def test_the_layer_table_places_every_module():
    table = layer_table(ARCHITECTURE.read_text())
    unplaced = sorted(m for m in all_modules() if layer_of(m, table) is None)
    assert not unplaced, f"{ARCHITECTURE}: the layer table places none of {unplaced}"


def test_no_module_imports_a_higher_layer():
    table = layer_table(ARCHITECTURE.read_text())
    modules = all_modules()
    upward = []
    for name, path in modules.items():
        own = layer_of(name, table)
        for target in sorted(imported_modules(path, name, modules)):
            theirs = layer_of(target, table)
            if own is not None and theirs is not None and theirs > own:
                upward.append(f"{name} (layer {own}) imports {target} (layer {theirs})")
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_the_checker_sees_every_kind_of_import(tmp_path):
    """The parser must not miss the forms an upward import hides in (else the test above cannot fail)."""
    source = tmp_path / "probe.py"
    source.write_text("from typing import TYPE_CHECKING\nimport importlib\n"
                      "if TYPE_CHECKING:\n    from ..master.run import Result\n"
                      "def f():\n    from ..cli import runner\n    import vsj_cosim.study.sweep\n"
                      "    importlib.import_module('vsj_cosim.output.plots')\n")
    modules = {"vsj_cosim.fmi.probe": source, "vsj_cosim.cli.runner": source}
    found = imported_modules(source, "vsj_cosim.fmi.probe", modules)
    assert found == {"vsj_cosim.master.run", "vsj_cosim.cli.runner", "vsj_cosim.study.sweep",
                     "vsj_cosim.output.plots"}


def test_module_imports_form_no_cycle():
    modules = all_modules()
    graph = {name: imported_modules(path, name, modules) & set(modules) - {name} for name, path in modules.items()}
    # an import of a package runs its __init__: `from vsj_cosim.fmi import fmus` depends on vsj_cosim.fmi too,
    # which imports nothing, so the graph keeps only the named modules
    cycles = _cycles(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c + [c[0]]) for c in cycles)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each in a stable order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out
