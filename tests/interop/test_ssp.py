"""SSP 1.0 export/import: the package validates against the SSP XSDs shipped with fmpy, describes exactly
the scenario's system, round-trips through load_ssp, and bad packages give errors naming the element."""
from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import fmpy.ssp
import fmpy.ssp.ssd
from conftest import ROOT, built_fmu
from vsj_cosim.errors import ScenarioError
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario, validate
from vsj_cosim.interop.ssp import NS, PARAMETER_SET, load_ssp, read_ssp, write_ssp
from vsj_cosim.interop.ssp_export import enumerations_as_integers

SCHEMA_DIR = Path(fmpy.ssp.__file__).parent / "schema"


def schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def assert_valid(xml: bytes, xsd: str) -> None:
    s = schema(xsd)
    doc = etree.fromstring(xml)
    assert s.validate(doc), f"{xsd}: " + "; ".join(str(e) for e in s.error_log)


@pytest.fixture(scope="module")
def sine(fmu_dir):
    for name in ("VSJPlant", "VSJStiffnessController", "VSJSignal"):
        built_fmu(fmu_dir, name)
    return load_scenario(ROOT / "scenarios" / "paper_sine.toml", ["experiment.stop_time=0.05"])


@pytest.fixture(scope="module")
def package(sine, tmp_path_factory) -> Path:
    return write_ssp(sine, tmp_path_factory.mktemp("ssp") / "sine.ssp")


def test_package_layout_and_schema(package, sine):
    with zipfile.ZipFile(package) as zf:
        names = set(zf.namelist())
        assert "SystemStructure.ssd" in names
        assert_valid(zf.read("SystemStructure.ssd"), "SystemStructureDescription.xsd")
        ssvs = sorted(n for n in names if n.endswith(".ssv"))
        assert ssvs == sorted(f"resources/{i}.ssv" for i, s in sine.system.instances.items() if s.parameters)
        for n in ssvs:
            assert_valid(zf.read(n), "SystemStructureParameterValues.xsd")
        # one copy per FMU file: the built FMU, its Enumerations declared as Integer for the OSP tools
        fmus = {n for n in names if n.endswith(".fmu")}
        assert fmus == {f"resources/{s.fmu.name}" for s in sine.system.instances.values()}
        for spec in sine.system.instances.values():
            expected = enumerations_as_integers(spec.fmu) or spec.fmu.read_bytes()
            assert hashlib.sha256(zf.read(f"resources/{spec.fmu.name}")).digest() == \
                hashlib.sha256(expected).digest()
    # fmpy's own reader validates too (it raises on a schema violation)
    ssd = fmpy.ssp.ssd.read_ssd(str(package))
    assert sorted(c.name for c in ssd.system.elements) == sorted(sine.system.instances)


def test_package_describes_exactly_the_scenario(package, sine):
    system = read_ssp(package)
    assert system.start_time == sine.experiment.start_time and system.stop_time == sine.experiment.stop_time
    assert system.step == sine.experiment.step and system.algorithm == sine.experiment.algorithm
    assert system.record == sine.experiment.record
    assert sorted(system.connections) == sorted(
        (c.src_instance, c.src_variable, c.dst_instance, c.dst_variable) for c in sine.system.connections)
    for name, spec in sine.system.instances.items():
        comp = system.components[name]
        assert comp.source == f"resources/{spec.fmu.name}"
        bound = comp.parameter_sets.get(PARAMETER_SET, {})
        assert bound == spec.parameters  # exact: floats are written in round-trip form
        for var, value in bound.items():
            assert type(value) is type(spec.parameters[var]), var
    # the step is in the annotation libcosim reads
    root = etree.fromstring(zipfile.ZipFile(package).read("SystemStructure.ssd"))
    base = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                     "osp:FixedStepAlgorithm", NS)
    assert base is not None and float(base.get("baseStepSize")) == sine.experiment.step
    # every connected input is declared (kind input), unconnected inputs are not (fmpy.ssp zeroes them)
    plant = system.components["plant"].connectors
    assert plant["tau_R"].kind == "input" and plant["tau_R"].type == "Real"
    assert "tau_M" not in plant and "tau_L" not in plant
    assert system.components["controller"].connectors["saturated"].type == "Boolean"


def test_load_ssp_round_trip_runs_identically(package, sine):
    back = load_ssp(package)
    assert back.experiment.algorithm == sine.experiment.algorithm and back.experiment.step == sine.experiment.step
    assert back.experiment.record == sine.experiment.record
    assert {n: s.parameters for n, s in back.system.instances.items()} == \
        {n: s.parameters for n, s in sine.system.instances.items()}
    assert set(back.system.connections) == set(sine.system.connections)
    a, b = run_scenario(sine, log=lambda _m: None), run_scenario(back, log=lambda _m: None)
    assert np.array_equal(a.time, b.time)
    for name in sine.experiment.record:
        assert np.array_equal(a.values[name], b.values[name]), name


def _rewrite(src: Path, dst: Path, edit) -> Path:
    """Copy an .ssp, passing SystemStructure.ssd through edit(text) -> text."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dst


def test_third_party_package_without_our_annotation(package, tmp_path):
    """Another tool's SSP: the step comes from the OSP annotation, Jacobi is assumed, record = outputs."""
    def strip(text: str) -> str:
        start = text.index('<ssc:Annotation type="org.vsj-cosim">')
        end = text.index("</ssc:Annotation>", start) + len("</ssc:Annotation>")
        return text[:start] + text[end:]
    sc = load_ssp(_rewrite(package, tmp_path / "other.ssp", strip))
    assert sc.experiment.step == 1e-3 and sc.experiment.algorithm == "jacobi"
    assert "plant.theta_R" in sc.experiment.record and "controller.tau_R" in sc.experiment.record


@pytest.mark.parametrize("edit, key, message", [
    (lambda t: t.replace(' stopTime="0.05"', ""), "ssd:DefaultExperiment", "no stopTime"),
    (lambda t: t.replace('baseStepSize="0.001"', 'baseStepSize="fast"').replace(
        'stepSize="0.001" ', ""), "FixedStepAlgorithm@baseStepSize", "not a number"),
    (lambda t: t.replace('endConnector="tau_R"', 'endConnector="tau_X"'), "ssd:Connection",
     "declares no connector 'tau_X'"),
    (lambda t: t.replace('endConnector="tau_R" />', 'endConnector="tau_R">'
                         '<ssc:LinearTransformation factor="2"/></ssd:Connection>'),
     "ssd:Connection", "transformations are not supported"),
    (lambda t: t.replace('version="1.0"', 'version="2.0"', 1), "SystemStructure.ssd", "not supported"),
])
def test_bad_package_names_the_element(package, tmp_path, edit, key, message):
    bad = _rewrite(package, tmp_path / "bad.ssp", edit)
    with pytest.raises(ScenarioError) as err:
        load_ssp(bad)
    assert key in str(err.value) and message in str(err.value)
    assert str(bad) in str(err.value)


def test_not_a_package(tmp_path):
    p = tmp_path / "x.ssp"
    p.write_text("hello")
    with pytest.raises(ScenarioError, match="not an SSP package"):
        load_ssp(p)
    empty = tmp_path / "e.ssp"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "")
    with pytest.raises(ScenarioError, match="SystemStructure.ssd: missing"):
        load_ssp(empty)


def test_unknown_parameter_is_rejected_on_export(sine, tmp_path):
    import copy
    bad = copy.deepcopy(sine)
    bad.system.instances["plant"].parameters["no_such"] = 1.0
    with pytest.raises(ScenarioError, match="no variable 'no_such'"):
        write_ssp(bad, tmp_path / "bad.ssp")
    assert not (tmp_path / "bad.ssp").exists()  # nothing half-written


def test_two_fmus_with_the_same_file_name_get_distinct_resources(sine, tmp_path, fmu_dir):
    """Instances of different FMU files that share a file name must not overwrite each other."""
    other = tmp_path / "elsewhere" / "VSJSignal.fmu"
    other.parent.mkdir()
    other.write_bytes(built_fmu(fmu_dir, "VSJSignal").read_bytes() + b"")  # same name, other file
    data = {"name": "dup", "experiment": {"stop_time": 0.01, "step": 1e-3},
            "instances": {"a": {"fmu": str(built_fmu(fmu_dir, "VSJSignal"))}, "b": {"fmu": str(other)}}}
    sc = validate(data, tmp_path / "dup.toml")
    system = read_ssp(write_ssp(sc, tmp_path / "dup.ssp"))
    assert system.components["a"].source != system.components["b"].source


def test_enumerations_become_integers_only_in_the_package_copy(sine, tmp_path):
    """ECOS and libcosim ignore FMI 2.0 Enumeration variables: the package's copy declares them Integer
    (same value references, starts and binary); without the option the copies are byte-identical."""
    from fmpy.validation import validate_fmu

    plant = sine.system.instances["plant"].fmu
    original = {v.name: v for v in fmpy.read_model_description(str(plant)).modelVariables}
    assert original["springLaw"].type == "Enumeration"
    patched = tmp_path / "VSJPlant.fmu"
    patched.write_bytes(enumerations_as_integers(plant))
    assert validate_fmu(str(patched)) == []
    changed = {v.name: v for v in fmpy.read_model_description(str(patched)).modelVariables}
    assert changed["springLaw"].type == "Integer"
    for name, var in original.items():
        assert (changed[name].valueReference, changed[name].start) == (var.valueReference, var.start), name
        if var.type != "Enumeration":
            assert changed[name].type == var.type, name
    with zipfile.ZipFile(plant) as a, zipfile.ZipFile(patched) as b:
        assert {i.filename for i in a.infolist()} == {i.filename for i in b.infolist()}
        assert a.read("binaries/linux64/VSJPlant.so") == b.read("binaries/linux64/VSJPlant.so")
    kept = write_ssp(sine, tmp_path / "kept.ssp", enumerations_as_integer=False)
    with zipfile.ZipFile(kept) as zf:
        for spec in sine.system.instances.values():
            assert zf.read(f"resources/{spec.fmu.name}") == spec.fmu.read_bytes()


def test_the_archive_is_checked_before_the_ssd_is_read(package, monkeypatch):
    """The archive limits come from the zip's directory before a member is read (issue 25: a 5 GiB
    SystemStructure.ssd was read into memory first: MemoryError). Here the limit is lowered below the package's
    size and reading a member raises MemoryError, as that .ssd would: the size error must come first."""
    from vsj_cosim.fmi import fmus

    total = sum(m.file_size for m in zipfile.ZipFile(package).infolist())
    monkeypatch.setattr(fmus, "ARCHIVE_MAX_BYTES", total - 1)
    monkeypatch.setattr(zipfile.ZipFile, "read", lambda *_a, **_k: (_ for _ in ()).throw(MemoryError()))
    with pytest.raises(ScenarioError, match="unpacks to .* more than the limit") as err:
        read_ssp(package)
    assert str(package) in str(err.value)


def test_an_unparsable_ssv_is_one_line_naming_the_file(package, tmp_path):
    with zipfile.ZipFile(package) as zin:
        ssv = next(n for n in zin.namelist() if n.endswith(".ssv"))
    bad = tmp_path / "bad_ssv.ssp"
    with zipfile.ZipFile(package) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.namelist():
            zout.writestr(item, b"<ssv:ParameterSet oops" if item == ssv else zin.read(item))
    with pytest.raises(ScenarioError) as err:
        load_ssp(bad)
    text = str(err.value)
    assert f"{bad}: {ssv}: not well-formed XML" in text and "\n" not in text
