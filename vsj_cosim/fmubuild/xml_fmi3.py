"""modelDescription.xml (and sources/buildDescription.xml) for FMI 3.0 co-simulation, generated from
the same model spec as FMI 2.0. FMI 3.0 names the types Float64 / Int32 / Boolean / Enumeration
(an Enumeration is reached with fmi3Get/SetInt64), puts the value attributes on the variable, refers
to variables by value reference in ModelStructure, and requires one independent variable: `time`,
with the value reference after the model's variables (fmi3_layer.c reads it as the FMU's time)."""
from __future__ import annotations

from .spec import Model, Variable
from .xml_fmi2 import (initial_unknowns, log_categories_and_experiment, quoteattr, type_definitions,
                       unit_definitions, value_attributes, variable_attributes)

LAYER_SOURCES = ["fmu_core.c", "fmi3_layer.c"]
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def time_vr(model: Model) -> int:
    return len(model.variables)


def _element(v: Variable) -> str:
    return "Enumeration" if v.enum else FMI3_TYPES[v.type]


def _variable(v: Variable, units: dict, states: dict[str, Variable]) -> str:
    attrs = variable_attributes(v) + value_attributes(v, units)
    if v.derivative:  # FMI 3.0 names the state by its value reference
        attrs.append(f'derivative="{states[v.derivative].vr}"')
    return f"    <{_element(v)} {' '.join(attrs)}/>"


def generate_model_description(model: Model, units: dict) -> str:
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<fmiModelDescription fmiVersion="3.0" modelName="{model.name}" instantiationToken="{model.guid}"',
           f'  description={quoteattr(model.description)}',
           f'  version="{model.version}" generationTool="vsj-cosim build_fmu.py --fmi-version 3"',
           '  variableNamingConvention="structured">']
    if model.model_exchange:
        # with continuous states, fmi3CompletedIntegratorStep checks the accepted state (the ranges doStep checks)
        needed = "true" if model.states else "false"
        out += [f'  <ModelExchange modelIdentifier="{model.name}" canGetAndSetFMUState="true" canSerializeFMUState="true"',
                '    canBeInstantiatedOnlyOncePerProcess="false" providesDirectionalDerivatives="false"',
                f'    providesAdjointDerivatives="false" needsCompletedIntegratorStep="{needed}"/>']
    out += [f'  <CoSimulation modelIdentifier="{model.name}" canHandleVariableCommunicationStepSize="true"',
           '    canGetAndSetFMUState="true" canSerializeFMUState="true" canBeInstantiatedOnlyOncePerProcess="false"',
           '    providesDirectionalDerivatives="false" providesAdjointDerivatives="false"',
           '    maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false"',
           '    hasEventMode="false" providesEvaluateDiscreteStates="false"/>',
           "  <UnitDefinitions>"]
    out += unit_definitions(model, units, extra=("s",))
    out += ["  </UnitDefinitions>"]
    out += type_definitions(model, ("EnumerationType",))
    out += log_categories_and_experiment(model, "fmi3")
    out += ["  <ModelVariables>",
            f'    <Float64 name="time" valueReference="{time_vr(model)}" causality="independent" '
            'variability="continuous" description="simulation time" unit="s"/>']
    states = {v.name: v for v in model.states}
    out += [_variable(v, units, states) for v in model.variables]
    out += ["  </ModelVariables>", "  <ModelStructure>"]
    # dependencies="": no output depends directly on an input (no direct feed-through).
    outputs = [v for v in model.variables if v.causality == "output"]
    out += [f'    <Output valueReference="{v.vr}" dependencies=""/>' for v in outputs]
    out += [f'    <ContinuousStateDerivative valueReference="{v.vr}"/>' for v in model.derivatives]
    out += [f'    <InitialUnknown valueReference="{v.vr}"/>' for v in initial_unknowns(model)]
    out += [f'    <EventIndicator valueReference="{v.vr}"/>' for v in model.event_indicators]
    out += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(out)


def generate_build_description(model: Model) -> str:
    """sources/buildDescription.xml: FMI 3.0's list of the C files (FMI 2.0 lists them in SourceFiles)."""
    files = "\n".join(f'      <SourceFile name="{f}"/>' for f in LAYER_SOURCES + model.model_sources())
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{model.name}">\n    <SourceFileSet language="C99">\n'
            f"{files}\n    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n")
