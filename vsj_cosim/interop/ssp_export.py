"""SSP 1.0 export of a scenario (`write_ssp`): SystemStructure.ssd, the FMUs under resources/ and one
.ssv parameter file per instance; see vsj_cosim.interop.ssp for the layout and the annotations."""
from __future__ import annotations

import io
import re
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING
from xml.etree import ElementTree as ET

from ..output.atomic import write_bytes
from ..errors import ScenarioError
from ..fmi.fmus import model_description
from ..fmi.types import base_type
from .ssp_names import OSP_ANNOTATION, PARAMETER_SET, SSD_NAME, VSJ_ANNOTATION, qname

if TYPE_CHECKING:
    from ..system.scenario import Scenario

KINDS = {"input": "input", "output": "output", "parameter": "parameter",
         "calculatedParameter": "calculatedParameter"}


def ssp_type(fmi_type: str) -> str:
    """The SSP 1.0 type element (ssc:/ssv:) of an FMI 2.0 or 3.0 variable type: SSP 1.0 knows Real, Integer,
    Boolean, String, Enumeration and Binary, so FMI 3.0's Float64/Float32 are Real and Int8..UInt64 Integer;
    Enumerations are written as Integer (see enumerations_as_integers)."""
    base = base_type(fmi_type)
    return base if base in ("Real", "Integer", "Boolean", "String", "Binary") else "Integer"


def _fmt(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))  # shortest round-trip form: the engines read back the same double


def _variables(fmu: Path) -> dict:
    return {v.name: v for v in model_description(fmu).modelVariables}


def _ssv(instance: str, parameters: dict[str, float | int | bool], variables: dict, fmu: Path) -> bytes:
    root = ET.Element(qname("ssv:ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
    params = ET.SubElement(root, qname("ssv:Parameters"))
    for name, value in parameters.items():
        var = variables.get(name)
        if var is None:
            raise ScenarioError(None, f"instances.{instance}.parameters.{name}",
                                f"{fmu.name} has no variable '{name}'")
        p = ET.SubElement(params, qname("ssv:Parameter"), {"name": name})
        typ = ssp_type(var.type)
        ET.SubElement(p, qname(f"ssv:{typ}"), {"value": _fmt(value) if typ != "String" else str(value)})
    return _xml_bytes(root)


def _xml_bytes(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    buf = io.BytesIO()
    ET.ElementTree(root).write(buf, encoding="UTF-8", xml_declaration=True)
    return buf.getvalue() + b"\n"


def _connector_names(scenario: "Scenario", instance: str, variables: dict) -> list[str]:
    """Connectors of one component: every connection endpoint and every recorded variable that an
    SSP connector can carry. Unconnected inputs are deliberately left out even when recorded:
    fmpy's SSP simulator writes 0.0 to every declared input connector before each step, which
    would overwrite the value bound in the .ssv file."""
    names: list[str] = []
    for c in scenario.system.connections:
        if c.src_instance == instance:
            names.append(c.src_variable)
        if c.dst_instance == instance:
            names.append(c.dst_variable)
    connected_inputs = {c.dst_variable for c in scenario.system.connections if c.dst_instance == instance}
    for rec in scenario.experiment.record:
        inst, _, var = rec.partition(".")
        if inst != instance or var not in variables:
            continue
        causality = variables[var].causality
        if causality == "input" and var not in connected_inputs:
            continue
        if causality in KINDS:
            names.append(var)
    return list(dict.fromkeys(names))


def build_ssd(scenario: "Scenario", sources: dict[str, str]) -> bytes:
    """The SystemStructure.ssd text of `scenario`; `sources` maps instance -> path in the package."""
    root = ET.Element(qname("ssd:SystemStructureDescription"), {"version": "1.0", "name": scenario.name})
    system = ET.SubElement(root, qname("ssd:System"), {"name": scenario.name})
    if scenario.description:
        system.set("description", scenario.description)
    elements = ET.SubElement(system, qname("ssd:Elements"))
    for name, spec in scenario.system.instances.items():
        variables = _variables(spec.fmu)
        comp = ET.SubElement(elements, qname("ssd:Component"), {
            "name": name, "type": "application/x-fmu-sharedlibrary", "source": sources[name]})
        names = _connector_names(scenario, name, variables)
        if names:
            conns = ET.SubElement(comp, qname("ssd:Connectors"))
            for var in names:
                if var not in variables:
                    raise ScenarioError(scenario.path, f"connections ({name}.{var})",
                                        f"{spec.fmu.name} has no variable '{var}'")
                v = variables[var]
                el = ET.SubElement(conns, qname("ssd:Connector"), {"name": var, "kind": KINDS[v.causality]})
                ET.SubElement(el, qname(f"ssc:{ssp_type(v.type)}"))
        if spec.parameters:
            bindings = ET.SubElement(comp, qname("ssd:ParameterBindings"))
            ET.SubElement(bindings, qname("ssd:ParameterBinding"), {"source": f"resources/{name}.ssv"})
    if scenario.system.connections:
        connections = ET.SubElement(system, qname("ssd:Connections"))
        for c in scenario.system.connections:
            ET.SubElement(connections, qname("ssd:Connection"), {
                "startElement": c.src_instance, "startConnector": c.src_variable,
                "endElement": c.dst_instance, "endConnector": c.dst_variable})
    experiment = ET.SubElement(root, qname("ssd:DefaultExperiment"), {
        "startTime": _fmt(float(scenario.experiment.start_time)), "stopTime": _fmt(float(scenario.experiment.stop_time))})
    annotations = ET.SubElement(experiment, qname("ssd:Annotations"))
    osp = ET.SubElement(annotations, qname("ssc:Annotation"), {"type": OSP_ANNOTATION})
    algorithm = ET.SubElement(osp, qname("osp:Algorithm"))
    ET.SubElement(algorithm, qname("osp:FixedStepAlgorithm"), {"baseStepSize": _fmt(float(scenario.experiment.step))})
    ours = ET.SubElement(annotations, qname("ssc:Annotation"), {"type": VSJ_ANNOTATION})
    master = ET.SubElement(ours, qname("vsj:Master"), {
        "stepSize": _fmt(float(scenario.experiment.step)), "algorithm": scenario.experiment.algorithm})
    for rec in scenario.experiment.record:
        ET.SubElement(master, qname("vsj:Record"), {"variable": rec})
    return _xml_bytes(root)


_ENUM_ELEMENT = re.compile(rb'<Enumeration\s+declaredType="[^"]*"')


def enumerations_as_integers(fmu: Path) -> bytes | None:
    """The FMU's bytes with every FMI 2.0 Enumeration variable declared as Integer, or None when it has
    none. ECOS 0.7.2 and libcosim 0.11.2 ignore Enumeration variables ("FMI 2.0 Enumeration variable
    type not supported, variable ... will be ignored"), so a parameter set cannot reach them; as
    Integer they are set through fmi2SetInteger, the function FMI 2.0 prescribes for Enumerations
    anyway, so the binary and every value stay the same. Only the package's copy changes."""
    with zipfile.ZipFile(fmu) as src:
        xml = src.read("modelDescription.xml")
        if not _ENUM_ELEMENT.search(xml):
            return None
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
            for info in src.infolist():
                data = src.read(info)
                if info.filename == "modelDescription.xml":
                    data = _ENUM_ELEMENT.sub(b"<Integer", xml)
                dst.writestr(info, data)
    return buf.getvalue()


def write_ssp(scenario: "Scenario", path: Path, enumerations_as_integer: bool = True) -> Path:
    """Write `scenario` as an SSP 1.0 package at `path` (atomically) and return the path.

    With `enumerations_as_integer` (the default, for the OSP tools the package is meant for) the FMUs'
    Enumeration variables are declared as Integer in the package's copies (enumerations_as_integers)."""
    path = Path(path)
    sources: dict[str, str] = {}
    resources: dict[str, Path] = {}  # package path -> FMU file; instances of one FMU share a copy
    for name, spec in scenario.system.instances.items():
        fmu = Path(spec.fmu)
        if not fmu.is_file():
            raise ScenarioError(scenario.path, f"instances.{name}.fmu", f"no FMU file at {fmu}")
        target = f"resources/{fmu.name}"
        if target in resources and resources[target].resolve() != fmu.resolve():
            target = f"resources/{name}_{fmu.name}"  # two different FMUs with the same file name
        resources[target] = fmu
        sources[name] = target
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(SSD_NAME, build_ssd(scenario, sources))
        for name, spec in scenario.system.instances.items():
            if spec.parameters:
                zf.writestr(f"resources/{name}.ssv",
                            _ssv(name, spec.parameters, _variables(spec.fmu), spec.fmu))
        for target, fmu in resources.items():
            patched = enumerations_as_integers(fmu) if enumerations_as_integer else None
            if patched is None:
                zf.write(fmu, target)
            else:
                zf.writestr(target, patched)
    write_bytes(path, buf.getvalue())
    return path
