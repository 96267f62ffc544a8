"""Flat view of an FMU's model variables (type, causality, unit, min/max), read once through fmpy."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from . import fmus
from .types import NUMERIC, base_type, kind_of

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class VariableInfo:
    name: str
    vr: int
    type: str            # Real | Integer | Boolean | String | Enumeration
    causality: str
    variability: str
    unit: str            # "" when the FMU declares none
    base: tuple | None   # (exponents..., factor, offset) from the unit definition, if any
    min: float | None
    max: float | None
    start: float | int | bool | str | None
    description: str
    items: tuple[tuple[str, int], ...] = ()  # an Enumeration's (item name, value) pairs, in declaration order
    fmi_version: int = 2  # of the FMU: decides the get/set functions (types.kind_of)

    @property
    def kind(self) -> str:
        """The native type of the get/set call that exchanges this variable (types.KINDS)."""
        return kind_of(self.type, self.fmi_version)

    def same_unit(self, other: "VariableInfo") -> bool:
        """Equal names, or unit definitions with the same base-unit exponents, factor and offset."""
        if self.unit == other.unit:
            return True
        return self.base is not None and other.base is not None and self.base == other.base


def _number(text, typ: str):
    if text is None:
        return None
    if base_type(typ) == "Real":
        return float(text)
    if base_type(typ) == "Integer":
        return int(text)
    if typ == "Boolean":
        return text in (True, "true", "1", 1)
    return text


def _dimensions(v) -> str:  # noqa: ANN001 - fmpy ModelVariable
    """'3 x 3', or for a size held by a structural parameter 'n x 3' (the parameter's name, else its vr)."""
    sizes = []
    for d in v.dimensions:
        if d.start is not None:
            sizes.append(str(d.start))
        else:
            sizes.append(d.variable.name if d.variable is not None else f"size of valueReference {d.valueReference}")
    return " x ".join(sizes)


@functools.lru_cache(maxsize=64)
def _table(path: str, mtime: float) -> dict[str, VariableInfo]:
    md = fmus.model_description(Path(path))
    if md.fmiVersion not in ("1.0", "2.0", "3.0"):
        raise ValueError(f"FMI version {md.fmiVersion}: only FMI 1.0, 2.0 and 3.0 are supported")
    version = int(md.fmiVersion[0])
    if md.coSimulation is None and md.modelExchange is None:
        raise ValueError("the FMU declares neither co-simulation nor model exchange")
    bases = {}
    for u in md.unitDefinitions:
        b = u.baseUnit
        if b is not None:
            bases[u.name] = tuple(getattr(b, k, 0) for k in BASE_UNITS) + (float(b.factor), float(b.offset))
    out = {}
    for v in md.modelVariables:
        dt = v.declaredType
        unit = v.unit or (dt.unit if dt is not None and getattr(dt, "unit", None) else "") or ""
        vmin = v.min if v.min is not None else (getattr(dt, "min", None) if dt is not None else None)
        vmax = v.max if v.max is not None else (getattr(dt, "max", None) if dt is not None else None)
        num = v.type if v.type != "Boolean" else "Real"
        if version == 3 and v.causality == "independent":
            continue  # FMI 3.0 declares time as a variable; the master's time axis is its own
        if v.dimensions:  # FMI 3.0 arrays: refused here, before their start ("1 0 0 ...") is read as a number
            raise ValueError(f"arrays are not supported (variable {v.name}, dimensions {_dimensions(v)}): this master "
                             "exchanges, sets and records scalar variables only")
        out[v.name] = VariableInfo(
            name=v.name, vr=v.valueReference, type=v.type, causality=v.causality,
            variability=v.variability or "continuous", unit=unit, base=bases.get(unit),
            min=None if vmin is None or v.type not in NUMERIC else _number(vmin, num),
            max=None if vmax is None or v.type not in NUMERIC else _number(vmax, num),
            start=_number(v.start, v.type), description=v.description or "",
            items=tuple((i.name, int(i.value)) for i in dt.items) if v.type == "Enumeration" and dt is not None else (),
            fmi_version=version)
    return out


def variable_table(fmu: Path) -> dict[str, VariableInfo]:
    return _table(str(fmu), fmu.stat().st_mtime)


def log_categories(fmu: Path) -> list[str]:
    return [c.name for c in fmus.model_description(fmu).logCategories]
