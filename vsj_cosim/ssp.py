"""SSP 1.0 export (`write_ssp`) and import (`load_ssp`, `read_ssp`) of co-simulation scenarios.

An exported package holds SystemStructure.ssd at its root, one copy of every FMU under resources/,
and one .ssv parameter file per instance bound to its component. Start and stop time go in
ssd:DefaultExperiment. SSP 1.0 has no standard place for the communication step, so it is written
in the annotations the tools read:
  - com.opensimulationplatform  <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=.../>  (libcosim)
  - org.vsj-cosim               <vsj:Master stepSize= algorithm=> + the recorded variables (us)
ECOS and fmpy's SSP simulator read no step from the file: our engine wrappers pass it to them.
The element prefixes ssd:/ssc:/ssv:/osp: are fixed on purpose: libcosim and ECOS match the literal
prefixed names (boost property_tree and pugixml do not resolve XML namespaces).
"""
from __future__ import annotations

import hashlib
import io
import re
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING
from xml.etree import ElementTree as ET

from .atomic import write_bytes
from .errors import ScenarioError
from .fmus import model_description

if TYPE_CHECKING:
    from .scenario import Scenario

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "vsj": "urn:vsj-cosim:ssp-annotations:1",
}
OSP_ANNOTATION = "com.opensimulationplatform"
VSJ_ANNOTATION = "org.vsj-cosim"
# One parameter-set name for every component: ECOS merges the bindings of all components by set
# name and applies exactly one named set (ecos --parameterSet / EcosSimulation.init(parameter_set=)).
PARAMETER_SET = "scenario"
SSD_NAME = "SystemStructure.ssd"
KINDS = {"input": "input", "output": "output", "parameter": "parameter",
         "calculatedParameter": "calculatedParameter"}

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _q(prefixed: str) -> str:
    prefix, local = prefixed.split(":")
    return f"{{{NS[prefix]}}}{local}"


# ---------------------------------------------------------------- parsed form (shared by engines)
@dataclass
class SspConnector:
    name: str
    kind: str
    type: str  # Real | Integer | Boolean | String | "" (no type element)


@dataclass
class SspComponent:
    name: str
    source: str  # path inside the package, e.g. resources/VSJPlant.fmu
    connectors: dict[str, SspConnector] = field(default_factory=dict)
    parameter_sets: dict[str, dict[str, float | int | bool | str]] = field(default_factory=dict)


@dataclass
class SspSystem:
    """What an SSP package says, independent of any engine."""
    path: Path
    name: str
    description: str
    components: dict[str, SspComponent]
    connections: list[tuple[str, str, str, str]]  # (src inst, src var, dst inst, dst var)
    start_time: float
    stop_time: float | None
    step: float | None  # from our annotation, else the OSP one
    algorithm: str | None
    record: list[str]


def _fmt(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))  # shortest round-trip form: the engines read back the same double


def _variables(fmu: Path) -> dict:
    return {v.name: v for v in model_description(fmu).modelVariables}


# ---------------------------------------------------------------- export
def _ssv(instance: str, parameters: dict[str, float | int | bool], variables: dict, fmu: Path) -> bytes:
    root = ET.Element(_q("ssv:ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
    params = ET.SubElement(root, _q("ssv:Parameters"))
    for name, value in parameters.items():
        var = variables.get(name)
        if var is None:
            raise ScenarioError(None, f"instances.{instance}.parameters.{name}",
                                f"{fmu.name} has no variable '{name}'")
        p = ET.SubElement(params, _q("ssv:Parameter"), {"name": name})
        typ = var.type if var.type in ("Real", "Integer", "Boolean", "String") else "Integer"
        ET.SubElement(p, _q(f"ssv:{typ}"), {"value": _fmt(value) if typ != "String" else str(value)})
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
    for c in scenario.connections:
        if c.src_instance == instance:
            names.append(c.src_variable)
        if c.dst_instance == instance:
            names.append(c.dst_variable)
    connected_inputs = {c.dst_variable for c in scenario.connections if c.dst_instance == instance}
    for rec in scenario.record:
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
    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": scenario.name})
    system = ET.SubElement(root, _q("ssd:System"), {"name": scenario.name})
    if scenario.description:
        system.set("description", scenario.description)
    elements = ET.SubElement(system, _q("ssd:Elements"))
    for name, spec in scenario.instances.items():
        variables = _variables(spec.fmu)
        comp = ET.SubElement(elements, _q("ssd:Component"), {
            "name": name, "type": "application/x-fmu-sharedlibrary", "source": sources[name]})
        names = _connector_names(scenario, name, variables)
        if names:
            conns = ET.SubElement(comp, _q("ssd:Connectors"))
            for var in names:
                if var not in variables:
                    raise ScenarioError(scenario.path, f"connections ({name}.{var})",
                                        f"{spec.fmu.name} has no variable '{var}'")
                v = variables[var]
                el = ET.SubElement(conns, _q("ssd:Connector"), {"name": var, "kind": KINDS[v.causality]})
                ET.SubElement(el, _q(f"ssc:{v.type if v.type != 'Enumeration' else 'Integer'}"))
        if spec.parameters:
            bindings = ET.SubElement(comp, _q("ssd:ParameterBindings"))
            ET.SubElement(bindings, _q("ssd:ParameterBinding"), {"source": f"resources/{name}.ssv"})
    if scenario.connections:
        connections = ET.SubElement(system, _q("ssd:Connections"))
        for c in scenario.connections:
            ET.SubElement(connections, _q("ssd:Connection"), {
                "startElement": c.src_instance, "startConnector": c.src_variable,
                "endElement": c.dst_instance, "endConnector": c.dst_variable})
    experiment = ET.SubElement(root, _q("ssd:DefaultExperiment"), {
        "startTime": _fmt(float(scenario.start_time)), "stopTime": _fmt(float(scenario.stop_time))})
    annotations = ET.SubElement(experiment, _q("ssd:Annotations"))
    osp = ET.SubElement(annotations, _q("ssc:Annotation"), {"type": OSP_ANNOTATION})
    algorithm = ET.SubElement(osp, _q("osp:Algorithm"))
    ET.SubElement(algorithm, _q("osp:FixedStepAlgorithm"), {"baseStepSize": _fmt(float(scenario.step))})
    ours = ET.SubElement(annotations, _q("ssc:Annotation"), {"type": VSJ_ANNOTATION})
    master = ET.SubElement(ours, _q("vsj:Master"), {
        "stepSize": _fmt(float(scenario.step)), "algorithm": scenario.algorithm})
    for rec in scenario.record:
        ET.SubElement(master, _q("vsj:Record"), {"variable": rec})
    return _xml_bytes(root)


def write_ssp(scenario: "Scenario", path: Path) -> Path:
    """Write `scenario` as an SSP 1.0 package at `path` (atomically) and return the path."""
    path = Path(path)
    sources: dict[str, str] = {}
    resources: dict[str, Path] = {}  # package path -> FMU file; instances of one FMU share a copy
    for name, spec in scenario.instances.items():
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
        for name, spec in scenario.instances.items():
            if spec.parameters:
                zf.writestr(f"resources/{name}.ssv",
                            _ssv(name, spec.parameters, _variables(spec.fmu), spec.fmu))
        for target, fmu in resources.items():
            zf.write(fmu, target)
    write_bytes(path, buf.getvalue())
    return path


# ---------------------------------------------------------------- import
def _value(el: ET.Element, ssp: Path, where: str) -> float | int | bool | str:
    tag = el.tag.split("}")[-1]
    raw = el.get("value")
    if raw is None:
        raise ScenarioError(ssp, where, f"ssv:{tag} has no value attribute")
    try:
        if tag == "Real":
            return float(raw)
        if tag in ("Integer", "Enumeration"):
            return int(raw)
        if tag == "Boolean":
            if raw not in ("true", "false", "1", "0"):
                raise ValueError(raw)
            return raw in ("true", "1")
        if tag == "String":
            return raw
    except ValueError:
        raise ScenarioError(ssp, where, f"ssv:{tag} value {raw!r} is not a valid {tag}") from None
    raise ScenarioError(ssp, where, f"unsupported parameter type ssv:{tag}")


def _parameter_set(root: ET.Element, ssp: Path, where: str) -> tuple[str, dict]:
    if root.tag != _q("ssv:ParameterSet"):
        raise ScenarioError(ssp, where, f"expected ssv:ParameterSet, found {root.tag}")
    values: dict[str, float | int | bool | str] = {}
    for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name", "")
        typed = [c for c in p if c.tag.startswith("{" + NS["ssv"] + "}")]
        if not typed:
            raise ScenarioError(ssp, f"{where} parameter {name}", "no ssv:Real/Integer/Boolean/String value")
        values[name] = _value(typed[0], ssp, f"{where} parameter {name}")
    return root.get("name", ""), values


def _float_attr(el: ET.Element, attr: str, ssp: Path, where: str) -> float | None:
    raw = el.get(attr)
    if raw is None:
        return None
    try:
        return float(raw)
    except ValueError:
        raise ScenarioError(ssp, f"{where}@{attr}", f"{raw!r} is not a number") from None


def read_ssp(path: Path) -> SspSystem:
    """Parse an .ssp package (or a folder holding SystemStructure.ssd) into an SspSystem.

    Supports one flat ssd:System of FMU components with direct connections, which is what every
    engine here can run; anything else is rejected with the element that is not supported."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(path, "", "no such SSP file")
    if path.is_dir():
        def read(name: str) -> bytes:
            return (path / name).read_bytes()
    else:
        if not zipfile.is_zipfile(path):
            raise ScenarioError(path, "", "not an SSP package (a zip file holding SystemStructure.ssd)")
        zf = zipfile.ZipFile(path)

        def read(name: str) -> bytes:
            return zf.read(name)
    try:
        root = ET.fromstring(read(SSD_NAME))
    except KeyError:
        raise ScenarioError(path, SSD_NAME, "missing at the package root") from None
    except ET.ParseError as exc:
        raise ScenarioError(path, SSD_NAME, f"not well-formed XML: {exc}") from None
    if root.tag != _q("ssd:SystemStructureDescription"):
        raise ScenarioError(path, SSD_NAME, f"root element is {root.tag}, expected ssd:SystemStructureDescription")
    if not root.get("version", "").startswith("1."):
        raise ScenarioError(path, SSD_NAME, f"SSP version {root.get('version')!r} is not supported (1.x expected)")
    system = root.find("ssd:System", NS)
    if system is None:
        raise ScenarioError(path, SSD_NAME, "no ssd:System element")
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        raise ScenarioError(path, "ssd:System/ssd:Elements/ssd:System", "nested systems are not supported")

    components: dict[str, SspComponent] = {}
    for el in system.findall("ssd:Elements/ssd:Component", NS):
        name = el.get("name", "")
        where = f"ssd:Component '{name}'"
        source = el.get("source")
        if not source:
            raise ScenarioError(path, where, "has no source attribute")
        if el.get("type", "application/x-fmu-sharedlibrary") != "application/x-fmu-sharedlibrary":
            raise ScenarioError(path, where, f"type {el.get('type')} is not an FMU")
        comp = SspComponent(name, source)
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            typed = [t.tag.split("}")[-1] for t in c if t.tag.startswith("{" + NS["ssc"] + "}")]
            comp.connectors[c.get("name", "")] = SspConnector(c.get("name", ""), c.get("kind", ""),
                                                             typed[0] if typed else "")
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            if b.get("prefix"):
                raise ScenarioError(path, f"{where} ssd:ParameterBinding", "the prefix attribute is not supported")
            if b.find("ssd:ParameterMapping", NS) is not None:
                raise ScenarioError(path, f"{where} ssd:ParameterBinding", "ssd:ParameterMapping is not supported")
            if b.get("source"):
                src = b.get("source")
                try:
                    pset = ET.fromstring(read(src))
                except KeyError:
                    raise ScenarioError(path, f"{where} ssd:ParameterBinding", f"no file {src} in the package") from None
                set_name, values = _parameter_set(pset, path, src)
            else:
                inline = b.find("ssd:ParameterValues/ssv:ParameterSet", NS)
                if inline is None:
                    continue
                set_name, values = _parameter_set(inline, path, f"{where} ssd:ParameterValues")
            comp.parameter_sets.setdefault(set_name, {}).update(values)
        components[name] = comp

    connections = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        ends = (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        label = f"ssd:Connection {ends[0]}.{ends[1]} -> {ends[2]}.{ends[3]}"
        if ends[0] is None or ends[2] is None:
            raise ScenarioError(path, label, "connections to system connectors are not supported")
        if any(ch.tag.endswith("Transformation") for ch in c):
            raise ScenarioError(path, label, "connection transformations are not supported")
        for inst, var in ((ends[0], ends[1]), (ends[2], ends[3])):
            if inst not in components:
                raise ScenarioError(path, label, f"no component named '{inst}'")
            if var not in components[inst].connectors:
                raise ScenarioError(path, label, f"component '{inst}' declares no connector '{var}'")
        connections.append(ends)  # type: ignore[arg-type]

    start, stop, step, algorithm, record = 0.0, None, None, None, []
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        start = _float_attr(exp, "startTime", path, "ssd:DefaultExperiment") or 0.0
        stop = _float_attr(exp, "stopTime", path, "ssd:DefaultExperiment")
        for ann in exp.findall("ssd:Annotations/ssc:Annotation", NS):
            if ann.get("type") == VSJ_ANNOTATION:
                master = ann.find("vsj:Master", NS)
                if master is not None:
                    step = _float_attr(master, "stepSize", path, "vsj:Master")
                    algorithm = master.get("algorithm")
                    record = [r.get("variable", "") for r in master.findall("vsj:Record", NS)]
            elif ann.get("type") == OSP_ANNOTATION and step is None:
                fixed = ann.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
                if fixed is not None:
                    step = _float_attr(fixed, "baseStepSize", path, "osp:FixedStepAlgorithm")
    return SspSystem(path, root.get("name", path.stem), system.get("description", ""), components,
                     connections, start, stop, step, algorithm, record)


def extract_dir(path: Path) -> Path:
    """A folder holding the unpacked package, keyed by its content hash so that repeated loads reuse
    it (the FMU paths of a loaded Scenario must outlive this call)."""
    path = Path(path)
    if path.is_dir():
        return path.resolve()
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    target = Path(tempfile.gettempdir()) / "vsj-cosim-ssp" / digest
    if not (target / SSD_NAME).is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{digest}.", dir=target.parent))
        with zipfile.ZipFile(path) as zf:
            zf.extractall(tmp)
        try:
            tmp.rename(target)
        except OSError:  # another process extracted it first
            pass
    return target


def load_ssp(path: Path, step: float | None = None, algorithm: str | None = None) -> "Scenario":
    """An SSP package as a validated Scenario our master can run (`vsj-cosim run FILE.ssp`).

    The package is turned into the same table a scenario TOML file holds and checked by the same
    validation, so errors name the offending instance/variable. The step comes from `step`, else our
    annotation, else the OSP one; the algorithm from `algorithm`, else our annotation, else Jacobi,
    which is what ECOS, libcosim and fmpy's SSP simulator use."""
    from .scenario import validate  # imported late: scenario.py imports the FMU tools

    path = Path(path).resolve()
    system = read_ssp(path)
    root = extract_dir(path)
    step = step if step is not None else system.step
    if step is None:
        raise ScenarioError(path, "ssd:DefaultExperiment",
                            "no communication step: the package has neither the org.vsj-cosim nor the "
                            "com.opensimulationplatform (osp:FixedStepAlgorithm baseStepSize) annotation; "
                            "pass the step explicitly (--step)")
    if system.stop_time is None:
        raise ScenarioError(path, "ssd:DefaultExperiment", "no stopTime attribute")
    instances = {}
    for name, comp in system.components.items():
        fmu = (root / comp.source).resolve()
        if not fmu.is_file():
            raise ScenarioError(path, f"ssd:Component '{name}'", f"source {comp.source} is not in the package")
        params: dict[str, float | int | bool | str] = {}
        # libcosim applies the first bound set when none is named; do the same.
        for values in list(comp.parameter_sets.values())[:1]:
            params.update(values)
        instances[name] = {"fmu": str(fmu), "parameters": params}
    data = {
        "name": re.sub(r"[^A-Za-z0-9_]", "_", system.name) or "ssp",
        "description": system.description,
        "experiment": {"start_time": system.start_time, "stop_time": system.stop_time, "step": step,
                       "algorithm": algorithm or system.algorithm or "jacobi"},
        "instances": instances,
        "connections": [{"from": f"{a}.{b}", "to": f"{c}.{d}"} for a, b, c, d in system.connections],
    }
    if system.record:
        data["record"] = list(system.record)
    return validate(data, path, build=False)
