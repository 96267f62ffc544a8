"""build_fmu.py and the VSJPlant .fmu it produces: fmpy validate, a complete modelDescription, the
FMU rebuilt from its own sources/ by `fmpy compile` gives the same results, byte-identical and
incremental rebuilds, and clear errors (no traceback) without a compiler or without fmpy."""
from __future__ import annotations

import math
import os
import platform
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from vsj_cosim import fmubuild
from conftest import ROOT
import plant_oracle as o
from fmu_helpers import fmpy_compiled_copy
from plant_driver import PlantFactory


def test_fmpy_validate_reports_no_problem(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []
    cli = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(plant_fmu)], capture_output=True, text=True)
    assert cli.returncode == 0 and "No problems found" in cli.stdout


def test_fmu_contents_and_model_description(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as z:
        names = set(z.namelist())
        md = ET.fromstring(z.read("modelDescription.xml"))
        assert b"docs/model.md" in z.read("documentation/index.html")
    assert "binaries/linux64/VSJPlant.so" in names and "documentation/index.html" in names
    listed = [f.get("name") for f in md.iter("File")]
    assert listed and all(f"sources/{f}" in names for f in listed)
    for header in ("fmi2_layer.h", "model.h", "model_vars.h", "ode.h", "vsj_physics.h"):
        assert f"sources/{header}" in names
    cs = md.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    assert md.find("DefaultExperiment").get("stopTime") is not None
    assert {c.get("name") for c in md.iter("Category")} >= {"logEvents", "logStatusError", "logStatusWarning"}
    units = {u.get("name"): u for u in md.iter("Unit")}
    assert {d.get("name") for d in units["rad"].iter("DisplayUnit")} == {"deg"}
    assert "mm" in {d.get("name") for d in units["m"].iter("DisplayUnit")}
    variables = list(md.iter("ScalarVariable"))
    outputs = [i + 1 for i, v in enumerate(variables) if v.get("causality") == "output"]
    structure = md.find("ModelStructure")
    assert [int(u.get("index")) for u in structure.find("Outputs")] == outputs
    initial = {int(u.get("index")) for u in structure.find("InitialUnknowns")}
    assert set(outputs) <= initial
    for v in variables:
        assert v.get("description"), v.get("name")
        if v.get("causality") == "parameter" and v.find("Real") is not None:
            real = v.find("Real")
            assert real.get("min") is not None and real.get("max") is not None, v.get("name")
            assert real.get("unit"), v.get("name")


def crank_run(fmu_path: Path) -> np.ndarray:
    """A dynamic run with stick-slip and an end stop: every code path of the model is used."""
    factory = PlantFactory(fmu_path)
    plant = factory.open()
    try:
        theta = math.radians(150)
        plant.initialize(theta_R_start=theta, phi_1_start=o.deflection_for_torque(20.0, o.length(theta)),
                         tau_M=0.5, tau_L=20.0, tau_R=0.112, solver__tolerance=1e-9)
        out = plant.run(np.linspace(0.0, 0.3, 301))
        plant.set(tau_R=-0.2)
        out2 = plant.run(np.linspace(0.3, 0.4, 101))
        return np.array([np.r_[out[k], out2[k]] for k in sorted(out)])
    finally:
        plant.close()
        factory.cleanup()


@pytest.mark.slow
def test_fmpy_compile_from_sources_gives_the_same_results(plant_fmu, tmp_path):
    """`fmpy compile` (CMake, Release, all warnings as errors) rebuilds the binary from sources/
    alone; it must give the same results as build_fmu.py's -O2 binary. Measured: bit-identical."""
    rebuilt = fmpy_compiled_copy(plant_fmu, tmp_path)
    ref, new = crank_run(plant_fmu), crank_run(rebuilt)
    if platform.machine() == "x86_64":
        # No FMA contraction on baseline x86-64 and no -ffast-math in either build: bit-identical.
        assert np.array_equal(new, ref)
    else:  # other targets may contract a*b+c into FMAs differently at -O2 and -O3
        assert np.max(np.abs(new - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


@pytest.mark.slow
def test_rebuild_is_byte_identical_and_incremental(tmp_path):
    messages: list[str] = []
    first = fmubuild.build_all(["VSJPlant"], out_dir=tmp_path / "a", force=True, log=messages.append)[0]
    data, mtime = first.read_bytes(), first.stat().st_mtime_ns
    fmubuild.build_all(["VSJPlant"], out_dir=tmp_path / "a", log=messages.append)
    assert messages[-1].startswith("up to date") and first.stat().st_mtime_ns == mtime
    fmubuild.build_all(["VSJPlant"], out_dir=tmp_path / "a", force=True, log=messages.append)
    assert messages[-1].startswith("built") and first.read_bytes() == data
    other = fmubuild.build_all(["VSJPlant"], out_dir=tmp_path / "b", log=messages.append)[0]
    assert other.read_bytes() == data  # independent of the output folder
    first.unlink()
    fmubuild.build_all(["VSJPlant"], out_dir=tmp_path / "a", log=messages.append)
    assert messages[-1].startswith("built") and first.read_bytes() == data


def run_build_script(tmp_path: Path, env: dict[str, str], prelude: str = "") -> subprocess.CompletedProcess:
    code = (f"import sys, runpy\n{prelude}\nsys.argv = ['build_fmu.py', 'VSJPlant', '--force', '--out', "
            f"{str(tmp_path / 'out')!r}]\nrunpy.run_path({str(ROOT / 'build_fmu.py')!r}, run_name='__main__')\n")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)


@pytest.mark.parametrize("case", ["CC=/nonexistent", "no cc on PATH"])
def test_missing_compiler_is_a_clear_error(tmp_path, case):
    empty = tmp_path / "bin"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "CC"} | {"PATH": str(empty)}
    if case == "CC=/nonexistent":
        env["CC"] = "/nonexistent"
    result = run_build_script(tmp_path, env)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    expected = "$CC is set to '/nonexistent'" if case == "CC=/nonexistent" else "no C compiler found"
    assert result.stderr.startswith("build_fmu.py: error: ") and expected in result.stderr
    assert not (tmp_path / "out" / "VSJPlant.fmu").exists()


def test_missing_fmpy_is_a_clear_error(tmp_path):
    result = run_build_script(tmp_path, dict(os.environ), prelude="sys.modules['fmpy'] = None  # import fails")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "fmpy is not installed" in result.stderr and "pip install fmpy" in result.stderr


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_fmi3_build_is_byte_identical_and_separate_from_fmi2(tmp_path):
    """--fmi-version 3: the same sources through fmi3_layer.c, into its own folder, reproducibly."""
    messages: list[str] = []
    first = fmubuild.build_all(["VSJSignal"], out_dir=tmp_path / "a", force=True, log=messages.append, fmi_version=3)[0]
    again = fmubuild.build_all(["VSJSignal"], out_dir=tmp_path / "b", log=messages.append, fmi_version=3)[0]
    fmi2 = fmubuild.build_all(["VSJSignal"], out_dir=tmp_path / "c", log=messages.append)[0]
    assert first.read_bytes() == again.read_bytes() != fmi2.read_bytes()
    with zipfile.ZipFile(first) as z:
        assert b'fmiVersion="3.0"' in z.read("modelDescription.xml") and "sources/fmi3_layer.c" in z.namelist()
    assert fmubuild.default_out(fmi_version=3).name == "fmi3"
    assert fmubuild.default_out(sanitize=True, fmi_version=3).name == "fmi3-asan"


def test_build_script_fmi_version_3_goes_to_its_own_folder(tmp_path):
    from vsj_cosim.fmubuild.builder import main
    assert main(["VSJSignal", "--fmi-version", "3"], default_dir=tmp_path / "fmus") == 0
    assert (tmp_path / "fmus-fmi3" / "VSJSignal.fmu").is_file() and not (tmp_path / "fmus").exists()


def test_unsupported_fmi_version_is_a_clear_error(tmp_path):
    with pytest.raises(fmubuild.BuildError, match="unsupported FMI version 4; supported: \\[2, 3\\]"):
        fmubuild.build_all(["VSJSignal"], out_dir=tmp_path / "x", fmi_version=4)
    assert not (tmp_path / "x").exists()
    result = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--fmi-version", "1"], capture_output=True,
                            text=True)
    assert result.returncode == 2 and "invalid choice: 1" in result.stderr and "Traceback" not in result.stderr


def test_cli_build_fmi_version_3(capsys):
    """vsj-cosim build --fmi-version 3 (here, not in test_fmi3.py: that file also runs under the ASan runtime,
    where importing the CLI's matplotlib aborts)."""
    from fmpy import read_model_description
    from vsj_cosim.cli import main
    assert main(["build", "--fmi-version", "3", "VSJSignal"]) == 0
    path = fmubuild.default_out(fmi_version=3) / "VSJSignal.fmu"
    assert str(path) in capsys.readouterr().out
    assert read_model_description(str(path)).fmiVersion == "3.0"
    assert main(["build", "--fmi-version", "3", "NoSuchFMU"]) == 2
