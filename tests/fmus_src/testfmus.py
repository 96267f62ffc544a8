"""Builds the test FMUs under tests/fmus_src/ (one folder each: a C file and its modelDescription.xml) with the
machine's C compiler and fmpy's FMI headers, into a folder of the test cache."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

HERE = Path(__file__).resolve().parent
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]


def build_test_fmu(name: str, out_dir: Path) -> Path:
    """tests/fmus_src/<name> -> out_dir/<name>.fmu (linux64 binary named by the model identifier)."""
    src = HERE / name
    xml = (src / "modelDescription.xml").read_text()
    ident = xml.split('modelIdentifier="', 1)[1].split('"', 1)[0]
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"{ident}.so"
    cc = shutil.which("cc") or shutil.which("gcc")
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([cc, *FLAGS, f"-I{include}", "-o", str(lib), *map(str, sorted(src.glob("*.c"))), "-lm"],
                   check=True, capture_output=True)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib, f"binaries/linux64/{ident}.so")
    return fmu


@pytest.fixture(scope="session")
def probe(tmp_path_factory) -> Path:
    """Probe.fmu: every FMI 2.0 type fed through, fmi2Error / Discard + terminated / NaN at set times
    (import this fixture into a test module: `from fmus_src.testfmus import probe`)."""
    return build_test_fmu("Probe", tmp_path_factory.mktemp("probe"))
