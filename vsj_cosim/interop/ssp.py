"""SSP 1.0 packages of co-simulation scenarios: import (`read_ssp`, `load_ssp`) here, export
(`write_ssp`) in vsj_cosim.interop.ssp_export, XML names in vsj_cosim.interop.ssp_names.

An exported package holds SystemStructure.ssd at its root, one copy of every FMU under resources/,
and one .ssv parameter file per instance bound to its component. Start and stop time go in
ssd:DefaultExperiment. SSP 1.0 has no standard place for the communication step, so it is written
in the annotations the tools read:
  - com.opensimulationplatform  <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=.../>  (libcosim)
  - org.vsj-cosim               <vsj:Master stepSize= algorithm=> + the recorded variables (us)
ECOS and fmpy's SSP simulator read no step from the file: our engine wrappers pass it to them.
"""
from __future__ import annotations

import hashlib
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable
from xml.etree import ElementTree as ET

from ..errors import ScenarioError
from .ssp_export import build_ssd, write_ssp
from .ssp_names import NS, OSP_ANNOTATION, PARAMETER_SET, SSD_NAME, VSJ_ANNOTATION, qname

if TYPE_CHECKING:
    from ..system.scenario import Scenario

__all__ = ["NS", "PARAMETER_SET", "SSD_NAME", "SspComponent", "SspConnector", "SspSystem", "build_ssd",
           "extract_dir", "load_ssp", "read_ssp", "write_ssp"]


# What read_ssp returns (the engine wrappers use it too)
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
    if root.tag != qname("ssv:ParameterSet"):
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
            from ..fmi.fmus import ARCHIVE_MAX_BYTES  # noqa: PLC0415

            try:
                size = (path / name).stat().st_size
                if size > ARCHIVE_MAX_BYTES:  # the archive's limit, for one file of an unpacked package
                    raise ScenarioError(path / name, "", f"{size / 2 ** 20:.0f} MiB, more than the limit of "
                                        f"{ARCHIVE_MAX_BYTES / 2 ** 20:.0f} MiB for a package's file")
                return (path / name).read_bytes()
            except FileNotFoundError:  # as a zip member would be: the callers name what is missing
                raise KeyError(name) from None

        return _parse(path, read)
    if not zipfile.is_zipfile(path):
        raise ScenarioError(path, "", "not an SSP package (a zip file holding SystemStructure.ssd)")
    from ..fmi.fmus import check_archive  # noqa: PLC0415

    check_archive(path)  # sizes from the zip's directory before a member is read (a 5 GiB .ssd: MemoryError)
    with zipfile.ZipFile(path) as zf:
        return _parse(path, zf.read)


def _parse(path: Path, read: Callable[[str], bytes]) -> SspSystem:
    """read_ssp on the package's files, `read(name)` raising KeyError for a missing one."""
    try:
        root = ET.fromstring(read(SSD_NAME))
    except KeyError:
        raise ScenarioError(path, SSD_NAME, "missing at the package root") from None
    except ET.ParseError as exc:
        raise ScenarioError(path, SSD_NAME, f"not well-formed XML: {exc}") from None
    if root.tag != qname("ssd:SystemStructureDescription"):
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
                except ET.ParseError as exc:
                    raise ScenarioError(path, src, f"not well-formed XML: {exc}") from None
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
    from ..fmi.fmus import check_archive  # noqa: PLC0415
    from ..resources import cache_dir  # noqa: PLC0415

    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    target = cache_dir("ssp") / digest  # private to the user: the packages' binaries are loaded from here
    if not (target / SSD_NAME).is_file():
        check_archive(path)  # size and member names before anything is written
        tmp = Path(tempfile.mkdtemp(prefix=f".{digest}.", dir=target.parent))
        try:
            with zipfile.ZipFile(path) as zf:
                zf.extractall(tmp)
            try:
                tmp.rename(target)
            except OSError:
                if not (target / SSD_NAME).is_file():  # not a lost race with another process: a real failure
                    raise
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return target


def component_source(package: Path, root: Path, name: str, source: str) -> Path:
    """The FMU a component's `source` names, which must be a file inside the package: no absolute path, no
    `..`, no URI scheme, and no link that resolves outside it (its native code would be loaded)."""
    where = f"ssd:Component '{name}'"
    if "\0" in source or "://" in source or source.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", source):
        raise ScenarioError(package, where, f"source {source!r} must be a relative path inside the package")
    if ".." in re.split(r"[\\/]", source):
        raise ScenarioError(package, where, f"source {source!r} leaves the package (..)")
    fmu = (root / source).resolve()
    if not fmu.is_relative_to(root.resolve()):
        raise ScenarioError(package, where, f"source {source!r} resolves outside the package (a link to {fmu})")
    if not fmu.is_file():
        raise ScenarioError(package, where, f"source {source} is not in the package")
    return fmu


def load_ssp(path: Path, step: float | None = None, algorithm: str | None = None) -> "Scenario":
    """An SSP package as a validated Scenario our master can run (`vsj-cosim run FILE.ssp`).

    The package is turned into the same table a scenario TOML file holds and checked by the same
    validation, so errors name the offending instance/variable. The step comes from `step`, else our
    annotation, else the OSP one; the algorithm from `algorithm`, else our annotation, else Jacobi,
    which is what ECOS, libcosim and fmpy's SSP simulator use."""
    from ..system.scenario import validate  # imported late: scenario.py imports the FMU tools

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
        fmu = component_source(path, root, name, comp.source)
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
    return validate(data, path)
