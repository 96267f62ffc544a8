"""Builds the test FMUs under tests/fmus_src/ (one folder each: a C file and its modelDescription.xml) with the
machine's C compiler and fmpy's FMI headers, into a folder of the test cache."""
from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

HERE = Path(__file__).resolve().parent
COMMON = HERE / "common"  # the layer the Real-only test FMUs share (real_cs.c)
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]


def fmi3_stubs(source: str, header: Path) -> str:
    """C definitions, returning fmi3Error (NULL, nothing), of every function fmi3FunctionTypes.h declares that
    `source` does not define: fmpy's FMU3Slave looks every one of them up when it loads the library."""
    return api_stubs(source, header, "fmi3")


def api_stubs(source: str, header: Path, prefix: str) -> str:
    """C definitions, returning <prefix>Error (NULL, nothing), of every function the FMI version's
    FunctionTypes.h declares that `source` does not define: fmpy looks every one of its interface's functions
    up when it loads the library (FMI 3.0 always; FMI 2.0 for our Model Exchange test FMUs and for the functions
    common/real_cs.c leaves out: serialization and derivatives)."""
    out = [f'#include "{prefix}Functions.h"\n']
    for ret, name, args in re.findall(rf"typedef\s+([\w ]+?\**)\s*({prefix}\w+)TYPE\s*\((.*?)\);", header.read_text(),
                                      re.S):
        if re.search(rf"\b{name}\s*\(", source):
            continue
        params = [a.strip() for a in args.split(",") if a.strip() and a.strip() != "void"]
        params = [_named(p, i) for i, p in enumerate(params)]
        args = ", ".join(params)
        names = [re.findall(r"(\w+)\s*(?:\[\])?$", p)[0] for p in params]
        body = "".join(f" (void){n};" for n in names)
        ret = ret.strip()
        result = "" if ret == "void" else f" return {prefix}Error;" if ret == f"{prefix}Status" else " return NULL;"
        out.append(f"{ret} {name}({args.strip() or 'void'}) {{{body}{result} }}\n")
    return "".join(out)


def _named(param: str, i: int) -> str:
    """A parameter declaration with a name (fmi2FunctionTypes.h leaves some unnamed: "fmi2Byte[]")."""
    words = [w for w in re.sub(r"\[\]|\*", " ", param).split() if w != "const"]
    if len(words) > 1:
        return param
    return param.replace("[]", f" arg{i}[]") if param.endswith("[]") else f"{param} arg{i}"


def build_test_fmu(name: str, out_dir: Path) -> Path:
    """tests/fmus_src/<name> -> out_dir/<name>.fmu (the platform's binary folder of its FMI version, the
    library named by the model identifier)."""
    src = HERE / name
    xml = (src / "modelDescription.xml").read_text()
    ident = xml.split('modelIdentifier="', 1)[1].split('"', 1)[0]
    fmi3 = 'fmiVersion="3.0"' in xml
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"{ident}.so"
    cc = shutil.which("cc") or shutil.which("gcc")
    include = Path(fmpy.__file__).parent / "c-code"
    sources = [str(p) for p in sorted(src.glob("*.c"))]
    layered = any('#include "real_cs.h"' in Path(p).read_text() for p in sources)  # a model on common/real_cs.c
    if layered:
        sources.append(str(COMMON / "real_cs.c"))
    if fmi3 or "<ModelExchange" in xml or layered:
        prefix = "fmi3" if fmi3 else "fmi2"
        stubs = out_dir / f"{ident}_stubs.c"
        expanded = "".join(subprocess.run([cc, "-E", f"-I{include}", f"-I{COMMON}", p], check=True,
                                          capture_output=True, text=True).stdout
                           for p in sources)  # the functions macros define too
        stubs.write_text(api_stubs(expanded, include / f"{prefix}FunctionTypes.h", prefix))
        sources.append(str(stubs))
    subprocess.run([cc, *FLAGS, f"-I{include}", f"-I{COMMON}", "-o", str(lib), *sources, "-lm"], check=True,
                   capture_output=True)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib, f"binaries/{'x86_64-linux' if fmi3 else 'linux64'}/{ident}.so")
    return fmu


@pytest.fixture(scope="session")
def probe(tmp_path_factory) -> Path:
    """Probe.fmu: every FMI 2.0 type fed through, fmi2Error / Discard + terminated / NaN at set times
    (import this fixture into a test module: `from fmus_src.testfmus import probe`)."""
    return build_test_fmu("Probe", tmp_path_factory.mktemp("probe"))


@pytest.fixture(scope="session")
def gain(tmp_path_factory) -> Path:
    """Gain.fmu: y = k u + b + c t with the direct feed-through declared in ModelStructure, clock = t without;
    its state can be got and set (`from fmus_src.testfmus import gain`)."""
    return build_test_fmu("Gain", tmp_path_factory.mktemp("gain"))
