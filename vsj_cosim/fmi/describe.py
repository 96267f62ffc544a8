"""What an FMU declares, as plain data for `vsj-cosim info`: identity, interfaces with their capability flags,
DefaultExperiment, units, and every model variable with causality, variability, type, unit, start and
bounds. Any FMU of FMI 1.0, 2.0 or 3.0 (co-simulation or model exchange: nothing here is run)."""
from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from . import fmus

# Capability flags per interface, in the order the standards list them; fmpy's attribute names where it
# reads them (it spells the FMI 2.0 state flags canGetAndSetFMUstate for both 2.0 and 3.0).
INTERFACE_FLAGS = ("needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess", "canGetAndSetFMUstate",
                   "canSerializeFMUstate", "canNotUseMemoryManagementFunctions", "providesDirectionalDerivative",
                   "providesAdjointDerivatives", "providesPerElementDependencies")
CO_SIMULATION_FLAGS = ("canHandleVariableCommunicationStepSize", "fixedInternalStepSize", "maxOutputDerivativeOrder",
                       "canInterpolateInputs", "canRunAsynchronuously", "providesIntermediateUpdate",
                       "mightReturnEarlyFromDoStep", "canReturnEarlyAfterIntermediateUpdate", "hasEventMode",
                       "providesEvaluateDiscreteStates")
MODEL_EXCHANGE_FLAGS = ("needsCompletedIntegratorStep", "providesEvaluateDiscreteStates")
# FMI 2.0 has no providesAdjointDerivatives etc., FMI 3.0 no canRunAsynchronuously / canNotUseMemory...:
# a flag the version does not define is left out rather than reported false.
NOT_IN = {2: {"providesAdjointDerivatives", "providesPerElementDependencies", "fixedInternalStepSize",
              "providesIntermediateUpdate", "mightReturnEarlyFromDoStep", "canReturnEarlyAfterIntermediateUpdate",
              "hasEventMode", "providesEvaluateDiscreteStates"},
          3: {"canNotUseMemoryManagementFunctions", "providesDirectionalDerivative", "canRunAsynchronuously",
              "needsCompletedIntegratorStep"}}
# The public names of the state flags (the standards capitalise State).
PUBLIC_NAME = {"canGetAndSetFMUstate": "canGetAndSetFMUState", "canSerializeFMUstate": "canSerializeFMUState"}


def describe(path: Path) -> dict[str, Any]:
    """The FMU at `path` as a JSON-ready dict; ScenarioError naming the file if it is not a readable FMU."""
    if not path.is_file():
        raise ScenarioError(path, "", "no such FMU file")
    try:
        md = fmus.model_description(path)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions for a bad archive or XML
        raise ScenarioError(path, "modelDescription.xml", f"not a readable FMU: {exc}") from None
    version = md.fmiVersion or "?"
    major = int(version[0]) if version[:1].isdigit() else 0
    interfaces: dict[str, dict[str, Any]] = {}
    for key, title, extra in (("coSimulation", "CoSimulation", CO_SIMULATION_FLAGS),
                              ("modelExchange", "ModelExchange", MODEL_EXCHANGE_FLAGS),
                              ("scheduledExecution", "ScheduledExecution", ())):
        interface = getattr(md, key, None)
        if interface is not None:
            interfaces[title] = _interface(interface, major, extra)
    if major == 1 and "CoSimulation" in interfaces:
        interfaces["CoSimulation"].update(_fmi1_capabilities(path))  # fmpy does not read FMI 1.0's
    units = {u.name: {"base": _base(u.baseUnit), "display": [{"name": d.name, "factor": float(d.factor),
                                                              "offset": float(d.offset)} for d in u.displayUnits]}
             for u in md.unitDefinitions}
    de = md.defaultExperiment
    return {
        "file": str(path),
        "fmiVersion": version,
        "modelName": md.modelName,
        "description": md.description or "",
        "guid": md.guid,  # FMI 3.0: the instantiationToken
        "generationTool": md.generationTool or "",
        "generationDateAndTime": md.generationDateAndTime or "",
        "author": md.author or "",
        "version": md.version or "",
        "license": md.license or "",
        "interfaces": interfaces,
        "defaultExperiment": None if de is None else {
            k: None if getattr(de, k) is None else float(getattr(de, k))
            for k in ("startTime", "stopTime", "tolerance", "stepSize")},
        "numberOfEventIndicators": md.numberOfEventIndicators,
        "logCategories": [c.name for c in md.logCategories],
        "units": units,
        "variables": [_variable(v) for v in md.modelVariables],
    }


def _interface(interface, major: int, extra: tuple[str, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {"modelIdentifier": interface.modelIdentifier}
    if major == 1:
        return out  # FMI 1.0 declares its capabilities elsewhere (_fmi1_capabilities)
    for flag in (*INTERFACE_FLAGS, *extra):
        if flag not in NOT_IN.get(major, ()) and hasattr(interface, flag):
            out[PUBLIC_NAME.get(flag, flag)] = getattr(interface, flag)
    return out


def _fmi1_capabilities(path: Path) -> dict[str, Any]:
    """FMI 1.0 co-simulation: the attributes of Implementation/CoSimulation_*/Capabilities, as declared."""
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.parse(io.BytesIO(z.read("modelDescription.xml"))).getroot()
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return {}
    caps = root.find("Implementation/*/Capabilities")
    if caps is None:
        return {}
    return {k: _literal(v) for k, v in caps.attrib.items()}


def _literal(text: str) -> bool | int | str:
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        return text


BASE_DEFAULTS = {"kg": 0, "m": 0, "s": 0, "A": 0, "K": 0, "mol": 0, "cd": 0, "rad": 0, "factor": 1.0, "offset": 0.0}


def _base(base) -> dict[str, float]:
    """The base unit's exponents, factor and offset that differ from the defaults (m/s: {"m": 1, "s": -1})."""
    if base is None:
        return {}
    return {k: getattr(base, k) for k, default in BASE_DEFAULTS.items() if float(getattr(base, k, default)) != default}


def _inherited(v, name: str):
    """A variable's attribute, else its declared type's (FMI 2.0/3.0 types carry unit, min, max...)."""
    own = getattr(v, name, None)
    if own is not None:
        return own
    dt = v.declaredType
    return getattr(dt, name, None) if dt is not None else None


def _variable(v) -> dict[str, Any]:
    dt = v.declaredType
    out = {"name": v.name, "valueReference": v.valueReference, "type": v.type, "causality": v.causality,
           "variability": v.variability, "initial": v.initial, "declaredType": dt.name if dt is not None else None,
           "unit": _inherited(v, "unit"), "displayUnit": _inherited(v, "displayUnit"),
           "start": v.start, "min": _inherited(v, "min"), "max": _inherited(v, "max"),
           "nominal": _inherited(v, "nominal"), "description": v.description or ""}
    if v.type == "Enumeration" and dt is not None:
        out["items"] = {i.name: int(i.value) for i in dt.items}
    if getattr(v, "dimensions", None):
        out["dimensions"] = [d.start if d.start is not None else f"vr {d.valueReference}" for d in v.dimensions]
    return out
