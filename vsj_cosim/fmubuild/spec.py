"""Reading and checking a model.toml: the model, its Enumeration types and its variables."""
from __future__ import annotations

import hashlib
import re
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path

GUID_NAMESPACE = uuid.UUID("6f1c3d2a-5b7e-4c1a-9d3e-0a5e7c2b9f10")

CAUSALITY_DEFAULT_VARIABILITY = {
    "parameter": "fixed", "calculatedParameter": "fixed",
    "input": "continuous", "output": "continuous", "local": "continuous",
}
# model.toml type -> C storage type, C VarType of the FMI layer. An Enumeration is stored as an int;
# FMI 2.0 reaches it through fmi2Get/SetInteger, FMI 3.0 through fmi3Get/SetInt64 (VT_ENUMERATION).
BASE_TYPES = {"Real": ("double", "VT_REAL"), "Integer": ("int", "VT_INTEGER"), "Boolean": ("int", "VT_BOOLEAN")}
ENUM_C_TYPE = ("int", "VT_ENUMERATION")
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*$")


class BuildError(Exception):
    """A problem the user can fix; printed without a traceback."""


@dataclass(frozen=True)
class EnumItem:
    name: str
    value: int
    description: str
    # inputs this item (a mode) reads as measurements: a scenario must connect them or drive them from an
    # input table (vsj_cosim.system.needs checks it; docs/scenarios.md)
    needs: tuple[str, ...] = ()


@dataclass
class EnumType:
    """An Enumeration type: TypeDefinitions in the XML, named constants `Type_item` in C."""
    name: str
    description: str
    items: list[EnumItem]

    def value_of(self, item: str) -> int | None:
        return next((i.value for i in self.items if i.name == item), None)


@dataclass
class Variable:
    name: str
    vr: int
    causality: str
    type: str = "Real"
    variability: str = ""
    unit: str | None = None
    display_unit: str | None = None
    start: float | int | bool | None = None
    min: float | None = None
    max: float | None = None
    description: str = ""
    enum: EnumType | None = None
    # Model Exchange: the name of the continuous state this variable is the time derivative of
    # (FMI's `derivative` attribute); the order of these variables is the order of the state vector
    derivative: str | None = None
    # Model Exchange: this variable holds one event indicator (FMI 3.0 lists it in ModelStructure;
    # FMI 2.0 only counts them); their order is the order of the indicator vector
    event_indicator: bool = False

    @property
    def c_name(self) -> str:
        """der(a.b) -> der_a_b: a derivative's FMI name is not a C identifier."""
        return self.name.replace("(", "_").replace(")", "").replace(".", "_")

    @property
    def base_type(self) -> str:
        """The FMI 2.0 type element: Real, Integer, Boolean or Enumeration."""
        return "Enumeration" if self.enum else self.type

    @property
    def c_type(self) -> tuple[str, str]:
        return ENUM_C_TYPE if self.enum else BASE_TYPES[self.type]

    @property
    def initial(self) -> str | None:
        if self.causality in ("output", "calculatedParameter", "local"):
            return "calculated"
        return None


@dataclass
class Model:
    name: str
    folder: Path
    description: str
    version: str
    common: list[str]
    experiment: dict
    types: list[EnumType] = field(default_factory=list)
    variables: list[Variable] = field(default_factory=list)
    guid: str = ""
    # [model].summary: the parameters a run's header and metrics.json name with their values, because they
    # decide what the model is (which drive, which reading of the rating): a reader must not have to guess
    summary: list[str] = field(default_factory=list)
    # [model].interfaces: "CS" always; "ME" adds Model Exchange (the model implements model_api.h's ME hooks)
    interfaces: list[str] = field(default_factory=lambda: ["CS"])

    @property
    def model_exchange(self) -> bool:
        return "ME" in self.interfaces

    @property
    def derivatives(self) -> list[Variable]:
        """The derivative variables, in the order of the continuous state vector."""
        return [v for v in self.variables if v.derivative]

    @property
    def states(self) -> list[Variable]:
        """The continuous states, in the order of their derivatives."""
        by_name = {v.name: v for v in self.variables}
        return [by_name[d.derivative] for d in self.derivatives if d.derivative]

    @property
    def event_indicators(self) -> list[Variable]:
        return [v for v in self.variables if v.event_indicator]

    @property
    def derived(self) -> list[Variable]:
        """Variables the model computes only when they are read (model_derived_variables in model_api.h): the
        derivatives, the event indicators and the states that are no output, which a co-simulation step
        would otherwise evaluate the right-hand side and the event functions once more for."""
        states = {v.name for v in self.states}
        return [v for v in self.variables
                if v.derivative or v.event_indicator or (v.name in states and v.causality == "local")]

    def model_sources(self) -> list[str]:
        """The C files every build of this model compiles, whatever its FMI version's layer."""
        return [f"{c}.c" for c in self.common] + ["model.c"]


def load_units(common: Path) -> dict:
    return tomllib.loads((common / "units.toml").read_text())["units"]


def _load_types(data: dict, where: str) -> list[EnumType]:
    types = []
    for i, raw in enumerate(data.get("type", [])):
        here = f"{where}: type[{i}]"
        unknown = set(raw) - {"name", "description", "items"}
        if unknown:
            raise BuildError(f"{here}: unknown key(s) {sorted(unknown)}")
        name = raw.get("name", "")
        if not _IDENT.match(name) or name in BASE_TYPES:
            raise BuildError(f"{here}: name '{name}' must be an identifier other than {sorted(BASE_TYPES)}")
        items = []
        for k, item in enumerate(raw.get("items", [])):
            iname, value = item.get("name", ""), item.get("value")
            if not _IDENT.match(iname) or not isinstance(value, int) or not item.get("description"):
                raise BuildError(f"{here} '{name}': items[{k}] needs an identifier name, an integer value and a "
                                 "description")
            unknown = set(item) - {"name", "value", "description", "needs"}
            needs = item.get("needs", [])
            if unknown or not isinstance(needs, list) or not all(isinstance(n, str) for n in needs):
                raise BuildError(f"{here} '{name}': items[{k}] may only have name, value, description and needs "
                                 "(an array of input names)")
            items.append(EnumItem(iname, value, item["description"], tuple(needs)))
        if not items or len({i.name for i in items}) != len(items) or len({i.value for i in items}) != len(items):
            raise BuildError(f"{here} '{name}': items must be non-empty with unique names and values")
        if [i.value for i in items] != list(range(items[0].value, items[0].value + len(items))):
            raise BuildError(f"{here} '{name}': item values must be consecutive (min/max are taken from them)")
        types.append(EnumType(name, raw.get("description", ""), items))
    return types


def load_model(folder: Path, common: Path) -> Model:
    path = folder / "model.toml"
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise BuildError(f"{path}: invalid TOML: {exc}") from None
    m = data.get("model", {})
    model = Model(name=m.get("name", folder.name), folder=folder, description=m.get("description", ""),
                  version=m.get("version", "0.0.0"), common=list(m.get("common", [])),
                  experiment=data.get("experiment", {}), types=_load_types(data, str(path)))
    if model.name != folder.name:
        raise BuildError(f"{path}: [model].name '{model.name}' must equal the folder name '{folder.name}'")
    interfaces = m.get("interfaces", ["CS"])
    if not isinstance(interfaces, list) or "CS" not in interfaces or not set(interfaces) <= {"CS", "ME"} \
            or len(set(interfaces)) != len(interfaces):
        raise BuildError(f"{path}: [model].interfaces must be [\"CS\"] or [\"CS\", \"ME\"], got {interfaces!r}")
    model.interfaces = list(interfaces)
    enums = {t.name: t for t in model.types}
    units = load_units(common)
    seen: set[str] = set()
    allowed = {"name", "causality", "type", "variability", "unit", "displayUnit", "start", "min", "max",
               "description", "derivative", "eventIndicator"}
    for i, raw in enumerate(data.get("variable", [])):
        where = f"{path}: variable[{i}]"
        unknown = set(raw) - allowed
        if unknown:
            raise BuildError(f"{where}: unknown key(s) {sorted(unknown)}")
        var = Variable(name=raw["name"], vr=i, causality=raw["causality"], type=raw.get("type", "Real"),
                       variability=raw.get("variability", ""), unit=raw.get("unit"),
                       display_unit=raw.get("displayUnit"), start=raw.get("start"), min=raw.get("min"),
                       max=raw.get("max"), description=raw.get("description", ""),
                       derivative=raw.get("derivative"), event_indicator=raw.get("eventIndicator", False))
        if var.name in seen:
            raise BuildError(f"{where}: duplicate name '{var.name}'")
        seen.add(var.name)
        if var.causality not in CAUSALITY_DEFAULT_VARIABILITY:
            raise BuildError(f"{where} '{var.name}': unknown causality '{var.causality}'")
        if var.type in enums:
            _bind_enum(var, enums[var.type], where)
        elif var.type not in BASE_TYPES:
            raise BuildError(f"{where} '{var.name}': type must be one of {sorted(BASE_TYPES)} or a [[type]] "
                             f"of this file ({sorted(enums)})")
        if not var.variability:
            var.variability = CAUSALITY_DEFAULT_VARIABILITY[var.causality]
            if var.base_type != "Real" and var.variability == "continuous":
                var.variability = "discrete"
        if var.causality in ("parameter", "input") and var.start is None:
            raise BuildError(f"{where} '{var.name}': a {var.causality} needs a start value")
        if var.causality == "parameter" and (var.min is None or var.max is None or not var.description):
            raise BuildError(f"{where} '{var.name}': every parameter needs min, max and a description")
        if var.start is not None and var.min is not None and var.max is not None:
            if not (var.min <= var.start <= var.max):
                raise BuildError(f"{where} '{var.name}': start {var.start} outside [{var.min}, {var.max}]")
        if var.unit is not None and var.unit not in units:
            raise BuildError(f"{where} '{var.name}': unit '{var.unit}' is not defined in {common / 'units.toml'}")
        if var.display_unit and var.display_unit not in units[var.unit].get("display", {}):
            raise BuildError(f"{where} '{var.name}': displayUnit '{var.display_unit}' is not a display unit of "
                             f"'{var.unit}'")
        model.variables.append(var)
    _check_model_exchange(model, str(path))
    model.summary = list(m.get("summary", []))
    parameters = {v.name for v in model.variables if v.causality == "parameter"}
    for name in model.summary:
        if name not in parameters:
            raise BuildError(f"{path}: [model].summary names '{name}', which is not a parameter of this model")
    inputs = {v.name for v in model.variables if v.causality == "input"}
    for enum in model.types:
        for item in enum.items:
            for need in item.needs:
                if need not in inputs:
                    raise BuildError(f"{path}: type '{enum.name}' item '{item.name}': needs '{need}', which is not "
                                     f"an input of this model (inputs: {sorted(inputs)})")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    model.guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{model.name}:{digest}")) + "}"
    return model


def _check_model_exchange(model: Model, where: str) -> None:
    """Derivatives name distinct continuous Real states; they and the event indicators are continuous Real
    locals or outputs (their values are the model's), and exist only in a model with Model Exchange."""
    by_name = {v.name: v for v in model.variables}
    claimed: set[str] = set()
    for v in model.variables:
        if not isinstance(v.event_indicator, bool):
            raise BuildError(f"{where}: variable '{v.name}': eventIndicator must be true or false")
        if v.derivative is not None and not (isinstance(v.derivative, str) and v.derivative):
            raise BuildError(f"{where}: variable '{v.name}': derivative must be the name of a state, got "
                             f"{v.derivative!r}")
        if not (v.derivative or v.event_indicator):
            continue
        role = "a derivative" if v.derivative else "an event indicator"
        if not model.model_exchange:
            raise BuildError(f"{where}: variable '{v.name}' is {role}, but [model].interfaces does not list \"ME\"")
        if v.derivative and v.event_indicator:
            raise BuildError(f"{where}: variable '{v.name}' cannot be both a derivative and an event indicator")
        if v.base_type != "Real" or v.variability != "continuous" or v.causality not in ("local", "output"):
            raise BuildError(f"{where}: variable '{v.name}' is {role}: it must be a continuous Real local or output")
        if v.derivative:
            state = by_name.get(v.derivative) if isinstance(v.derivative, str) else None
            if state is None or state.base_type != "Real" or state.variability != "continuous" \
                    or state.causality not in ("local", "output") or state.derivative or state.event_indicator:
                raise BuildError(f"{where}: variable '{v.name}': derivative = {v.derivative!r} must name a "
                                 "continuous Real local or output of this file that is not itself a derivative")
            if state.name in claimed:
                raise BuildError(f"{where}: variable '{v.name}': state '{state.name}' already has a derivative")
            claimed.add(state.name)


def _bind_enum(var: Variable, enum: EnumType, where: str) -> None:
    """An Enumeration variable takes its start as an item name; min/max are the item range."""
    var.enum = enum
    if var.unit is not None or var.min is not None or var.max is not None:
        raise BuildError(f"{where} '{var.name}': an Enumeration has no unit, min or max (they come from its items)")
    if var.start is not None:
        value = enum.value_of(var.start) if isinstance(var.start, str) else None
        if value is None:
            raise BuildError(f"{where} '{var.name}': start must be one of the item names "
                             f"{[i.name for i in enum.items]} of type {enum.name}")
        var.start = value
    var.min, var.max = enum.items[0].value, enum.items[-1].value
