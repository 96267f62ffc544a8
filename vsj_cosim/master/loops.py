"""Algebraic loops: connections that close a cycle through outputs depending directly on inputs (direct
feed-through, vsj_cosim.fmi.structure). Neither algorithm solves such a loop: Gauss-Seidel steps the instance it
breaks the loop at on the previous step's outputs of its upstream instances, Jacobi every instance on the
previous outputs, so the coupled values lag one communication step behind the consistent solution. The master
says so once per run (run.py) and `vsj-cosim validate` lists the loops."""
from __future__ import annotations

from dataclasses import dataclass

from ..fmi.structure import depends_on, feedthrough


@dataclass(frozen=True)
class AlgebraicLoop:
    """One loop: its instances (in the scenario's order) and connections ((source, destination) "inst.var")."""
    instances: tuple[str, ...]
    links: tuple[tuple[str, str], ...]

    @property
    def connections(self) -> tuple[str, ...]:
        return tuple(f"{src} -> {dst}" for src, dst in self.links)

    def warning(self) -> str:
        return (f"warning: algebraic loop through instances {', '.join(self.instances)} "
                f"(connections {', '.join(self.connections)}; each of these outputs depends directly on an input "
                "of the loop, as the FMUs' ModelStructure says or leaves undeclared): the loop is not iterated, "
                "its instances are stepped with a one-step lag")


def algebraic_loops(scenario) -> list[AlgebraicLoop]:
    """The scenario's algebraic loops (the strongly connected parts of the graph of connections and direct
    feed-through between connected variables), each once, in a stable order."""
    names = list(scenario.system.instances)
    tables = {inst: feedthrough(spec.fmu) for inst, spec in scenario.system.instances.items()}
    if not any(deps is None or deps for table in tables.values() for deps in table.values()):
        return []  # no output feeds through (our FMUs): no loop can be algebraic; a run pays only this
    edges: dict[str, set[str]] = {}
    outputs_of: dict[str, set[str]] = {}  # instance -> its outputs that feed a connection
    inputs_of: dict[str, set[str]] = {}   # instance -> its inputs a connection feeds
    for c in scenario.system.connections:
        src, dst = f"{c.src_instance}.{c.src_variable}", f"{c.dst_instance}.{c.dst_variable}"
        edges.setdefault(src, set()).add(dst)
        edges.setdefault(dst, set())
        outputs_of.setdefault(c.src_instance, set()).add(c.src_variable)
        inputs_of.setdefault(c.dst_instance, set()).add(c.dst_variable)
    for inst, inputs in inputs_of.items():
        for u in inputs:
            edges[f"{inst}.{u}"] |= {f"{inst}.{y}" for y in outputs_of.get(inst, ()) if depends_on(tables[inst], y, u)}
    loops = []
    for part in _strongly_connected(edges):
        if len(part) < 2:
            continue
        members = set(part)
        insts = sorted({ref.split(".", 1)[0] for ref in part}, key=names.index)
        links = [(f"{c.src_instance}.{c.src_variable}", f"{c.dst_instance}.{c.dst_variable}")
                 for c in scenario.system.connections
                 if f"{c.src_instance}.{c.src_variable}" in members and f"{c.dst_instance}.{c.dst_variable}" in members]
        loops.append(AlgebraicLoop(tuple(insts), tuple(links)))
    return sorted(loops, key=lambda loop: [names.index(i) for i in loop.instances])


def _strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components, iteratively (a large system must not hit the recursion limit)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, successors = work[-1]
            advanced = False
            for w in successors:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
            if low[v] == index[v]:
                part = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    part.append(w)
                    if w == v:
                        break
                out.append(sorted(part))
    return out
