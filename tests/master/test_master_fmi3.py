"""FMI 3.0 FMUs in the master (issue 13): `fmi_version = 3` on an instance of a project FMU picks its FMI 3.0
build; paper_sine and paper_random with every instance at FMI 3.0 give results identical bit for bit to the
FMI 2.0 run, in both backends (the C loop calls fmi3GetFloat64 etc. through pointers); FMI 2.0 and 3.0
instances mix in one scenario."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vsj_cosim.errors import ScenarioError
from vsj_cosim.fmi import fmus
from vsj_cosim.master.run import run_scenario
from vsj_cosim.resources import shipped_scenarios
from vsj_cosim.system.scenario import load_scenario, own_fmu_builds


@pytest.fixture(scope="module")
def fmi3_built() -> None:
    fmus.build(fmi_version=3, log=lambda _m: None)


def at_fmi3(name: str, tmp_path: Path, only: set[str] | None = None) -> Path:
    """The shipped scenario with `fmi_version = 3` on every instance (or those in `only`)."""
    text = (shipped_scenarios() / f"{name}.toml").read_text()
    out, current = [], None
    for line in text.splitlines():
        m = re.match(r"\[instances\.(\w+)\]", line)
        current = m.group(1) if m else current
        out.append(line)
        if re.match(r'fmu = "VSJ\w+"', line) and (only is None or current in only):
            out.append("fmi_version = 3")
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(out) + "\n")
    return path


@pytest.mark.parametrize("name", ["paper_sine", "paper_random"])
@pytest.mark.parametrize("engine", ["c", "python"])
def test_fmi3_run_equals_the_fmi2_run_bit_for_bit(fmi3_built, tmp_path, name, engine):
    ref = run_scenario(load_scenario(shipped_scenarios() / f"{name}.toml"), engine="c")
    sc = load_scenario(at_fmi3(name, tmp_path))
    assert {i.fmu.parent.name for i in sc.system.instances.values()} == {"fmi3"}
    assert {v.fmi_version for t in sc.system.variables.values() for v in t.values()} == {3}
    res = run_scenario(sc, engine=engine)
    assert res.status == "complete" and list(res.values) == list(ref.values)
    for key in ref.values:
        assert res.values[key].dtype == ref.values[key].dtype
        np.testing.assert_array_equal(res.values[key], ref.values[key], err_msg=key)
    np.testing.assert_array_equal(res.time, ref.time)


def test_fmi2_and_fmi3_instances_mix(fmi3_built, tmp_path):
    ref = run_scenario(load_scenario(shipped_scenarios() / "paper_sine.toml"))
    path = at_fmi3("paper_sine", tmp_path, only={"plant", "kref"})
    sc = load_scenario(path)
    assert {n: i.fmu.parent.name for n, i in sc.system.instances.items()} == {
        "kref": "fmi3", "dist": "fmi2", "controller": "fmi2", "plant": "fmi3"}
    for engine in ("c", "python"):
        res = run_scenario(sc, engine=engine)
        for key in ref.values:
            np.testing.assert_array_equal(res.values[key], ref.values[key], err_msg=key)


def test_own_fmu_builds_groups_names_by_fmi_version(tmp_path):
    assert own_fmu_builds(at_fmi3("paper_sine", tmp_path, only={"plant"})) == {
        2: ["VSJSignal", "VSJStiffnessController"], 3: ["VSJPlant"]}


def test_bad_fmi_version_is_a_scenario_error(fmi3_built, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[experiment]\nstop_time = 0.01\nstep = 1e-3\n[instances.p]\nfmu = "VSJPlant"\nfmi_version = 4\n')
    with pytest.raises(ScenarioError, match=r"instances\.p\.fmi_version.*expected 2 or 3"):
        load_scenario(path)
    fmi2_file = fmus.own_fmu_path("VSJPlant")
    path.write_text(f'[experiment]\nstop_time = 0.01\nstep = 1e-3\n[instances.p]\nfmu = "{fmi2_file}"\n'
                    'fmi_version = 3\n')
    with pytest.raises(ScenarioError, match="is an FMI 2.0 FMU, not FMI 3.0"):
        load_scenario(path)


def test_ssp_export_carries_fmi3_fmus(fmi3_built, tmp_path):
    """The SSP package of an all-FMI 3.0 scenario: components of type application/x-fmu-sharedlibrary, connectors
    typed per SSP 1.0 (Float64 -> ssc:Real), the FMI 3.0 FMUs inside; read back by our SSP reader and run, it
    gives the FMI 2.0 results bit for bit. (libcosim crashes on FMI 3.0 FMUs; fmpy.ssp and ECOS are not run.)"""
    import zipfile

    from vsj_cosim.interop.ssp import load_ssp
    from vsj_cosim.interop.ssp_export import write_ssp

    sc = load_scenario(at_fmi3("paper_sine", tmp_path))
    pkg = write_ssp(sc, tmp_path / "sine3.ssp")
    with zipfile.ZipFile(pkg) as z:
        ssd = z.read("SystemStructure.ssd").decode()
        plant_md = z.read("resources/VSJPlant.fmu")
    assert 'type="application/x-fmu-sharedlibrary"' in ssd and "<ssc:Real" in ssd and "Float64" not in ssd
    with zipfile.ZipFile(__import__("io").BytesIO(plant_md)) as fmu:
        assert 'fmiVersion="3.0"' in fmu.read("modelDescription.xml").decode()
    back = load_ssp(pkg)
    assert {v.fmi_version for t in back.system.variables.values() for v in t.values()} == {3}
    ref = run_scenario(load_scenario(shipped_scenarios() / "paper_sine.toml"))
    res = run_scenario(back)
    for key in ref.values:
        if key in res.values:
            np.testing.assert_array_equal(res.values[key], ref.values[key], err_msg=key)
