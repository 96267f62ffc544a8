"""modelDescription.xml for FMI 2.0 co-simulation, generated from the model spec."""
from __future__ import annotations

from .c_header import LOG_CATEGORIES
from .spec import Model, Variable


def quoteattr(text: str) -> str:
    """xml.sax.saxutils.quoteattr, imported only when a description is written: its import pulls in
    urllib, about 20 ms of every command's start (the build check imports this module)."""
    from xml.sax.saxutils import quoteattr as quote  # noqa: PLC0415

    return quote(text)


LAYER_SOURCES = ["fmu_core.c", "fmi2_layer.c"]


def xml_number(value: float | int | bool, typ: str) -> str:
    if typ == "Boolean":
        return "true" if value else "false"
    return repr(float(value)) if typ == "Real" else str(int(value))


def unit_definitions(model: Model, units: dict, indent: str = "    ", extra: tuple[str, ...] = ()) -> list[str]:
    """The <Unit> elements of the units the model's variables use (and `extra`): same in FMI 2.0 and 3.0."""
    out = []
    for name in sorted({v.unit for v in model.variables if v.unit} | set(extra)):
        spec = units[name]
        base = " ".join(f'{k}="{v}"' for k, v in spec.get("base", {}).items())
        out.append(f'{indent}<Unit name="{name}">')
        out.append(f"{indent}  <BaseUnit {base}/>" if base else f"{indent}  <BaseUnit/>")
        for dname, factor in spec.get("display", {}).items():
            out.append(f'{indent}  <DisplayUnit name="{dname}" factor="{repr(float(factor))}"/>')
        out.append(f"{indent}</Unit>")
    return out


def type_definitions(model: Model, elements: tuple[str, ...]) -> list[str]:
    """<TypeDefinitions>: each [[type]] (an Enumeration) as the nested `elements`, the first named and
    described, the innermost holding the items (FMI 2.0: SimpleType, Enumeration; FMI 3.0:
    EnumerationType)."""
    if not model.types:
        return []
    out = ["  <TypeDefinitions>"]
    for enum in model.types:
        indent = "    "
        for i, tag in enumerate(elements):
            named = f" name={quoteattr(enum.name)} description={quoteattr(enum.description)}" if i == 0 else ""
            out.append(f"{indent}<{tag}{named}>")
            indent += "  "
        out += [f'{indent}<Item name="{i.name}" value="{i.value}" description={quoteattr(i.description)}/>'
                for i in enum.items]
        for tag in reversed(elements):
            indent = indent[:-2]
            out.append(f"{indent}</{tag}>")
    out.append("  </TypeDefinitions>")
    return out


def variable_attributes(v: Variable) -> list[str]:
    """name, valueReference, causality, variability, initial, description: the same in FMI 2.0 and 3.0."""
    attrs = [f'name="{v.name}"', f'valueReference="{v.vr}"', f'causality="{v.causality}"',
             f'variability="{v.variability}"']
    if v.initial:
        attrs.append(f'initial="{v.initial}"')
    attrs.append(f"description={quoteattr(v.description)}")
    return attrs


def value_attributes(v: Variable, units: dict) -> list[str]:
    """declaredType, unit, displayUnit, start, min, max: the same attributes in FMI 2.0 (on the type
    element) and FMI 3.0 (on the variable)."""
    attrs = []
    if v.enum:
        attrs.append(f'declaredType="{v.enum.name}"')
    if v.unit:
        attrs.append(f'unit="{v.unit}"')
        display = v.display_unit or next(iter(units[v.unit].get("display", {})), None)
        if display:
            attrs.append(f'displayUnit="{display}"')
    typ = "Integer" if v.enum else v.type
    if v.start is not None:
        attrs.append(f'start="{xml_number(v.start, typ)}"')
    if v.min is not None and typ != "Boolean":
        attrs.append(f'min="{xml_number(v.min, typ)}"')
    if v.max is not None and typ != "Boolean":
        attrs.append(f'max="{xml_number(v.max, typ)}"')
    return attrs


def _type_element(v: Variable, units: dict, states: dict[str, Variable]) -> str:
    attrs = value_attributes(v, units)
    if v.derivative:  # FMI 2.0 names the state by its index in ModelVariables (1-based)
        attrs.append(f'derivative="{states[v.derivative].vr + 1}"')
    return f"      <{v.base_type} {' '.join(attrs)}/>"


def initial_unknowns(model: Model) -> list[Variable]:
    """Outputs, calculated parameters and (Model Exchange) the continuous states and their derivatives,
    all computed in initialization mode, in value reference order."""
    me = {v.name for v in model.states + model.derivatives}
    return [v for v in model.variables if v.causality in ("output", "calculatedParameter") or v.name in me]


def log_categories_and_experiment(model: Model, api: str) -> list[str]:
    """<LogCategories> (their descriptions name the FMI version's functions) and <DefaultExperiment>."""
    exp = model.experiment
    out = ["  <LogCategories>"]
    out += [f'    <Category name="{n}" description={quoteattr(d.replace("fmi2", api))}/>' for n, d in LOG_CATEGORIES]
    out += ["  </LogCategories>",
            f'  <DefaultExperiment startTime="{exp.get("startTime", 0.0)!r}" stopTime="{exp.get("stopTime", 1.0)!r}"'
            f' tolerance="{exp.get("tolerance", 1e-6)!r}" stepSize="{exp.get("stepSize", 1e-3)!r}"/>']
    return out


def generate_model_description(model: Model, units: dict) -> str:
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<fmiModelDescription fmiVersion="2.0" modelName="{model.name}" guid="{model.guid}"',
           f'  description={quoteattr(model.description)}',
           f'  version="{model.version}" generationTool="vsj-cosim build_fmu.py"',
           f'  variableNamingConvention="structured" numberOfEventIndicators="{len(model.event_indicators)}">']
    if model.model_exchange:
        # with continuous states, fmi2CompletedIntegratorStep checks the accepted state (the ranges doStep checks)
        needed = "false" if model.states else "true"
        out += [f'  <ModelExchange modelIdentifier="{model.name}" needsExecutionTool="false"',
                f'    completedIntegratorStepNotNeeded="{needed}" canBeInstantiatedOnlyOncePerProcess="false"',
                '    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"',
                '    providesDirectionalDerivative="false">', "    <SourceFiles>"]
        out += [f'      <File name="{f}"/>' for f in LAYER_SOURCES + model.model_sources()]
        out += ["    </SourceFiles>", "  </ModelExchange>"]
    out += [f'  <CoSimulation modelIdentifier="{model.name}" canHandleVariableCommunicationStepSize="true"',
           '    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"',
           '    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"',
           '    providesDirectionalDerivative="false">',
           "    <SourceFiles>"]
    out += [f'      <File name="{f}"/>' for f in LAYER_SOURCES + model.model_sources()]
    out += ["    </SourceFiles>", "  </CoSimulation>", "  <UnitDefinitions>"]
    out += unit_definitions(model, units)
    out += ["  </UnitDefinitions>"]
    out += type_definitions(model, ("SimpleType", "Enumeration"))
    out += log_categories_and_experiment(model, "fmi2")
    out += ["  <ModelVariables>"]
    states = {v.name: v for v in model.states}
    for v in model.variables:
        out.append(f"    <!-- index {v.vr + 1} -->")
        out.append(f"    <ScalarVariable {' '.join(variable_attributes(v))}>")
        out.append(_type_element(v, units, states))
        out.append("    </ScalarVariable>")
    out += ["  </ModelVariables>", "  <ModelStructure>"]
    outputs = [v for v in model.variables if v.causality == "output"]
    if outputs:
        out.append("    <Outputs>")
        # dependencies="": no output depends directly on an input (no direct feed-through).
        out += [f'      <Unknown index="{v.vr + 1}" dependencies=""/>' for v in outputs]
        out.append("    </Outputs>")
    if model.derivatives:  # no dependencies attribute: each may depend on every state and input
        out.append("    <Derivatives>")
        out += [f'      <Unknown index="{v.vr + 1}"/>' for v in model.derivatives]
        out.append("    </Derivatives>")
    initial = initial_unknowns(model)
    if initial:
        out.append("    <InitialUnknowns>")
        out += [f'      <Unknown index="{v.vr + 1}"/>' for v in initial]
        out.append("    </InitialUnknowns>")
    out += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(out)
