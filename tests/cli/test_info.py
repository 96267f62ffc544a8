"""`vsj-cosim info`: every variable an FMU declares, with the attributes its modelDescription.xml gives, checked
against the XML read here with ElementTree (not through fmpy, which `info` uses); our FMUs (FMI 2.0 and 3.0),
the C test FMUs (FMI 1.0 Lag1, FMI 3.0 Types3) and a pythonfmu FMU."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from fmus_src.testfmus import build_test_fmu
from vsj_cosim.cli import main
from vsj_cosim.fmi import fmus

UNIT_KEYS = ("unit", "displayUnit", "min", "max")


def declared(fmu: Path) -> tuple[ET.Element, dict[str, dict[str, str]]]:
    """The XML root and, per variable name, its causality, type and the attributes of its type element (FMI
    1.0/2.0: ScalarVariable with a <Real .../> child; FMI 3.0: <Float64 .../> under ModelVariables)."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for var in root.find("ModelVariables"):
        if var.tag == "ScalarVariable":
            typ = next(iter(var))
            attrs = {**typ.attrib, "type": typ.tag}
        else:
            attrs = {k: v for k, v in var.attrib.items() if k in (*UNIT_KEYS, "start")} | {"type": var.tag}
        out[var.get("name")] = {**attrs, "causality": var.get("causality", "local")}
    return root, out


def info_json(fmu: str, capsys, *extra: str) -> dict:
    assert main(["info", fmu, "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def check_against_xml(data: dict, fmu: Path) -> None:
    root, xml_vars = declared(fmu)
    assert [v["name"] for v in data["variables"]] == list(xml_vars)  # every variable, in declaration order
    assert data["fmiVersion"] == root.get("fmiVersion")
    for v in data["variables"]:
        want = xml_vars[v["name"]]
        # FMI 1.0 names causalities differently (internal/none); fmpy's reading of it is checked by the master's tests
        if root.get("fmiVersion") != "1.0":
            assert v["causality"] == want["causality"], v["name"]
        assert v["type"] == want["type"], v["name"]
        for key in UNIT_KEYS:
            if key in want:  # a value the variable itself declares (else it may come from its declared type)
                assert str(v[key]) == want[key] or float(v[key]) == float(want[key]), (v["name"], key)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", ["VSJPlant", "VSJStiffnessController", "VSJSignal"])
def test_info_on_our_fmus_lists_every_variable_and_the_capabilities(name, version, capsys):
    data = info_json(name, capsys, "--fmi-version", str(version))
    fmu = fmus.own_fmu_path(name, version)
    check_against_xml(data, fmu)
    root, _ = declared(fmu)
    cs = root.find("CoSimulation")
    flag = "canGetAndSetFMUstate" if version == 2 else "canGetAndSetFMUState"
    assert data["interfaces"]["CoSimulation"]["canGetAndSetFMUState"] is (cs.get(flag) == "true")
    assert data["interfaces"]["CoSimulation"]["modelIdentifier"] == name
    de = root.find("DefaultExperiment")
    assert data["defaultExperiment"]["stopTime"] == float(de.get("stopTime"))
    # the text form: one table row per variable, starting with its name, and its description in the row
    assert main(["info", name, "--fmi-version", str(version)]) == 0
    text = capsys.readouterr().out
    rows = {line.split()[0]: line for line in text.splitlines() if line.startswith("  ") and line.split()}
    for v in data["variables"]:
        assert v["name"] in rows, v["name"]
        if v["description"]:
            assert rows[v["name"]].endswith(v["description"]), v["name"]
    assert f"FMI {version}.0" in text and "DefaultExperiment: startTime = 0 s" in text


def test_info_on_the_plant_shows_units_display_units_and_bounds(capsys):
    by_name = {v["name"]: v for v in info_json("VSJPlant", capsys)["variables"]}
    # values of fmu_src/VSJPlant/model.toml, the source the modelDescription.xml is generated from
    assert by_name["spring.E"]["unit"] == "Pa" and by_name["spring.E"]["displayUnit"] == "GPa"
    assert float(by_name["spring.E"]["min"]) < float(by_name["spring.E"]["start"]) < float(by_name["spring.E"]["max"])
    assert by_name["tau_M"]["causality"] == "input" and by_name["tau_M"]["unit"] == "N.m"


def test_info_on_the_fmi1_and_fmi3_test_fmus(tmp_path, capsys):
    lag1 = build_test_fmu("Lag1", tmp_path)
    data = info_json(str(lag1), capsys)
    check_against_xml(data, lag1)
    caps = ET.fromstring(zipfile.ZipFile(lag1).read("modelDescription.xml")).find("Implementation/*/Capabilities")
    for key, value in caps.attrib.items():  # FMI 1.0 capabilities, which fmpy does not read
        assert str(data["interfaces"]["CoSimulation"][key]).lower() == value, key
    types3 = build_test_fmu("Types3", tmp_path)
    data = info_json(str(types3), capsys)
    check_against_xml(data, types3)
    assert {v["type"] for v in data["variables"]} >= {"Float32", "Int8", "UInt64", "Boolean"}
    assert data["defaultExperiment"]["stepSize"] == float(
        ET.fromstring(zipfile.ZipFile(types3).read("modelDescription.xml")).find("DefaultExperiment").get("stepSize"))


def test_info_on_a_pythonfmu_fmu(lag_fmu, capsys):
    data = info_json(str(lag_fmu), capsys)
    check_against_xml(data, lag_fmu)
    assert "pythonfmu" in data["generationTool"].lower()
    assert main(["info", str(lag_fmu)]) == 0
    assert "generation tool: " in capsys.readouterr().out


@pytest.mark.parametrize("arg, said", [
    ("NoSuchFMU", "NoSuchFMU: neither an .fmu file nor one of our FMUs (VSJPlant"),
    ("missing/x.fmu", "missing/x.fmu: no such FMU file"),
])
def test_info_on_what_is_not_an_fmu_names_it(arg, said, capsys):
    assert main(["info", arg]) == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err


def test_info_on_a_file_that_is_not_an_fmu(tmp_path, capsys):
    bad = tmp_path / "bad.fmu"
    bad.write_text("not a zip")
    assert main(["info", str(bad)]) == 2
    assert f"{bad}: modelDescription.xml: not a readable FMU" in capsys.readouterr().err
