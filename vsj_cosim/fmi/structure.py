"""Which outputs of an FMU depend directly on which of its inputs (direct feed-through), from the model
description's ModelStructure: FMI 2.0 <Outputs><Unknown dependencies="..."/>, FMI 3.0 <Output dependencies="..."/>.
An output whose dependencies are not given (no `dependencies` attribute, no entry at all, or an FMI 1.0 FMU,
which has no ModelStructure) may depend on every input: the FMI standard says to assume so, and so does this."""
from __future__ import annotations

import functools
import os
from pathlib import Path

from . import fmus


def feedthrough(fmu: Path) -> dict[str, frozenset[str] | None]:
    """Output name -> the names of the inputs it depends on directly; None: not declared (every input).
    Cached per process by (path, mtime, size), as the model description is: callers must not modify it."""
    st = os.stat(fmu)
    return _feedthrough(str(fmu), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=256)
def _feedthrough(fmu: str, _mtime_ns: int, _size: int) -> dict[str, frozenset[str] | None]:
    md = fmus.model_description(Path(fmu))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    declared: dict[str, frozenset[str] | None] = {}
    for unknown in getattr(md, "outputs", None) or []:
        deps = unknown.dependencies
        declared[unknown.variable.name] = None if deps is None else frozenset(d.name for d in deps if d.name in inputs)
    return {v.name: declared.get(v.name) for v in md.modelVariables if v.causality == "output"}


def depends_on(table: dict[str, frozenset[str] | None], output: str, input_name: str) -> bool:
    deps = table.get(output)
    return deps is None or input_name in deps
