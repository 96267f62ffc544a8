#!/usr/bin/env python3
"""Build the FMI 2.0 co-simulation FMUs under fmu_src/ with the machine's C compiler.

Each model folder holds a model.toml (the one source of truth for its variables) and model.c.
From model.toml this script generates the C storage and value references (model_vars.h) and
modelDescription.xml, so the two cannot drift. The FMI headers come from the installed fmpy.

    python build_fmu.py                 # build every FMU into build/fmus/
    python build_fmu.py VSJPlant --force
    python build_fmu.py --sanitize      # ASan + UBSan build into build/fmus-asan/
"""
from __future__ import annotations

import argparse
import fcntl
import hashlib
import html
import os
import re
import shutil
import subprocess
import sys
import tomllib
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"
COMMON = SRC / "common"
DEFAULT_OUT = ROOT / "build" / "fmus"
SANITIZE_OUT = ROOT / "build" / "fmus-asan"
GUID_NAMESPACE = uuid.UUID("6f1c3d2a-5b7e-4c1a-9d3e-0a5e7c2b9f10")
ZIP_DATE = (1980, 1, 1, 0, 0, 0)

# Order matters: the C layer indexes categories by this position (generated into model_vars.h).
LOG_CATEGORIES = [
    ("logEvents", "mode changes: stick/slip, end stops, saturation"),
    ("logStatusWarning", "messages returned with fmi2Warning"),
    ("logStatusError", "messages returned with fmi2Error (misuse, failed steps)"),
    ("logSolver", "integrator statistics of every fmi2DoStep"),
    ("logCalls", "every FMI function call"),
]

# -ffp-contract=off: no fused multiply-add, so results (e.g. the random signal) match bit for bit
# across compilers and targets that would otherwise contract a*b+c differently.
WARN_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off"]
RELEASE_FLAGS = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden"]
SANITIZE_FLAGS = ["-O1", "-g", "-fPIC", "-shared", "-fvisibility=hidden",
                  "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                  "-fno-omit-frame-pointer"]

CAUSALITY_DEFAULT_VARIABILITY = {
    "parameter": "fixed", "calculatedParameter": "fixed",
    "input": "continuous", "output": "continuous", "local": "continuous",
}
TYPES = {"Real": ("double", "VT_REAL"), "Integer": ("int", "VT_INTEGER"), "Boolean": ("int", "VT_BOOLEAN")}


class BuildError(Exception):
    """A problem the user can fix; printed without a traceback."""


@dataclass
class Variable:
    name: str
    vr: int
    causality: str
    type: str = "Real"
    variability: str = ""
    unit: str | None = None
    display_unit: str | None = None
    start: float | int | bool | None = None
    min: float | None = None
    max: float | None = None
    description: str = ""

    @property
    def c_name(self) -> str:
        return self.name.replace(".", "_")

    @property
    def initial(self) -> str | None:
        if self.causality in ("output", "calculatedParameter", "local"):
            return "calculated"
        return None


@dataclass
class Model:
    name: str
    folder: Path
    description: str
    version: str
    common: list[str]
    experiment: dict
    variables: list[Variable] = field(default_factory=list)
    guid: str = ""

    @property
    def source_files(self) -> list[str]:
        return ["fmi2_layer.c"] + [f"{c}.c" for c in self.common] + ["model.c"]


# ---------------------------------------------------------------- reading model.toml

def load_model(folder: Path) -> Model:
    path = folder / "model.toml"
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise BuildError(f"{path}: invalid TOML: {exc}") from None
    m = data.get("model", {})
    model = Model(name=m.get("name", folder.name), folder=folder, description=m.get("description", ""),
                  version=m.get("version", "0.0.0"), common=list(m.get("common", [])),
                  experiment=data.get("experiment", {}))
    if model.name != folder.name:
        raise BuildError(f"{path}: [model].name '{model.name}' must equal the folder name '{folder.name}'")
    units = load_units()
    seen: set[str] = set()
    for i, raw in enumerate(data.get("variable", [])):
        where = f"{path}: variable[{i}]"
        allowed = {"name", "causality", "type", "variability", "unit", "displayUnit", "start", "min", "max",
                   "description"}
        unknown = set(raw) - allowed
        if unknown:
            raise BuildError(f"{where}: unknown key(s) {sorted(unknown)}")
        var = Variable(name=raw["name"], vr=i, causality=raw["causality"], type=raw.get("type", "Real"),
                       variability=raw.get("variability", ""), unit=raw.get("unit"),
                       display_unit=raw.get("displayUnit"), start=raw.get("start"), min=raw.get("min"),
                       max=raw.get("max"), description=raw.get("description", ""))
        if var.name in seen:
            raise BuildError(f"{where}: duplicate name '{var.name}'")
        seen.add(var.name)
        if var.causality not in CAUSALITY_DEFAULT_VARIABILITY:
            raise BuildError(f"{where} '{var.name}': unknown causality '{var.causality}'")
        if var.type not in TYPES:
            raise BuildError(f"{where} '{var.name}': type must be one of {sorted(TYPES)}")
        if not var.variability:
            var.variability = CAUSALITY_DEFAULT_VARIABILITY[var.causality]
            if var.type != "Real" and var.variability == "continuous":
                var.variability = "discrete"
        if var.causality in ("parameter", "input") and var.start is None:
            raise BuildError(f"{where} '{var.name}': a {var.causality} needs a start value")
        if var.causality == "parameter" and (var.min is None or var.max is None or not var.description):
            raise BuildError(f"{where} '{var.name}': every parameter needs min, max and a description")
        if var.start is not None and var.min is not None and var.max is not None:
            if not (var.min <= var.start <= var.max):
                raise BuildError(f"{where} '{var.name}': start {var.start} outside [{var.min}, {var.max}]")
        if var.unit is not None and var.unit not in units:
            raise BuildError(f"{where} '{var.name}': unit '{var.unit}' is not defined in {COMMON / 'units.toml'}")
        if var.display_unit and var.display_unit not in units[var.unit].get("display", {}):
            raise BuildError(f"{where} '{var.name}': displayUnit '{var.display_unit}' is not a display unit of "
                             f"'{var.unit}'")
        model.variables.append(var)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    model.guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{model.name}:{digest}")) + "}"
    return model


def load_units() -> dict:
    return tomllib.loads((COMMON / "units.toml").read_text())["units"]


# ---------------------------------------------------------------- generated files

def c_literal(value: float | int | bool | None, typ: str) -> str:
    if value is None:
        return "0" if typ != "Real" else "0.0"
    if typ == "Real":
        text = repr(float(value))
        return text if any(ch in text for ch in ".en") else text + ".0"
    return str(int(value))


def xml_number(value: float | int | bool, typ: str) -> str:
    if typ == "Boolean":
        return "true" if value else "false"
    return repr(float(value)) if typ == "Real" else str(int(value))


def generate_header(model: Model) -> str:
    lines = [f"/* Generated by build_fmu.py from {model.name}/model.toml: do not edit. */",
             "#ifndef MODEL_VARS_H", "#define MODEL_VARS_H", "", "#include <stddef.h>", "",
             f'#define MODEL_NAME "{model.name}"', f'#define MODEL_GUID "{model.guid}"',
             f"#define N_VARIABLES {len(model.variables)}", f"#define N_LOG_CATEGORIES {len(LOG_CATEGORIES)}", "",
             "enum {"]
    lines += [f"    LOG_{re.sub(r'(?<!^)(?=[A-Z])', '_', name[3:]).upper()} = {i},"
              for i, (name, _) in enumerate(LOG_CATEGORIES)]
    lines += ["};", "", "#define LOG_CATEGORY_NAMES { " + ", ".join(f'"{n}"' for n, _ in LOG_CATEGORIES) + " }",
              "", "enum {"]
    lines += [f"    vr_{v.c_name} = {v.vr}," for v in model.variables]
    lines += ["};", "", "typedef struct {"]
    lines += [f"    {TYPES[v.type][0]} {v.c_name};" for v in model.variables]
    lines += ["} ModelVariables;", "", "#define MODEL_VARIABLE_TABLE { \\"]
    for v in model.variables:
        has_min, has_max = int(v.min is not None), int(v.max is not None)
        settable = "SET_NEVER"
        if v.causality == "input":
            settable = "SET_INPUT"
        elif v.causality == "parameter":
            settable = "SET_TUNABLE" if v.variability == "tunable" else "SET_FIXED"
        lines.append(f'    {{ "{v.name}", {TYPES[v.type][1]}, {settable}, offsetof(ModelVariables, {v.c_name}), '
                     f"{has_min}, {c_literal(v.min, 'Real')}, {has_max}, {c_literal(v.max, 'Real')} }}, \\")
    lines += ["}", "", "static inline void model_vars_set_defaults(ModelVariables *v)", "{"]
    lines += [f"    v->{v.c_name} = {c_literal(v.start, v.type)};" for v in model.variables]
    lines += ["}", "", "#endif", ""]
    return "\n".join(lines)


def generate_model_description(model: Model) -> str:
    units = load_units()
    used = sorted({v.unit for v in model.variables if v.unit})
    exp = model.experiment
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<fmiModelDescription fmiVersion="2.0" modelName="{model.name}" guid="{model.guid}"',
           f'  description={quoteattr(model.description)}',
           f'  version="{model.version}" generationTool="vsj-cosim build_fmu.py"',
           '  variableNamingConvention="structured" numberOfEventIndicators="0">',
           f'  <CoSimulation modelIdentifier="{model.name}" canHandleVariableCommunicationStepSize="true"',
           '    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"',
           '    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"',
           '    providesDirectionalDerivative="false">',
           "    <SourceFiles>"]
    out += [f'      <File name="{f}"/>' for f in model.source_files]
    out += ["    </SourceFiles>", "  </CoSimulation>", "  <UnitDefinitions>"]
    for name in used:
        spec = units[name]
        base = " ".join(f'{k}="{v}"' for k, v in spec.get("base", {}).items())
        out.append(f'    <Unit name="{name}">')
        out.append(f"      <BaseUnit {base}/>" if base else "      <BaseUnit/>")
        for dname, factor in spec.get("display", {}).items():
            out.append(f'      <DisplayUnit name="{dname}" factor="{repr(float(factor))}"/>')
        out.append("    </Unit>")
    out += ["  </UnitDefinitions>", "  <LogCategories>"]
    out += [f'    <Category name="{n}" description={quoteattr(d)}/>' for n, d in LOG_CATEGORIES]
    out += ["  </LogCategories>",
            f'  <DefaultExperiment startTime="{exp.get("startTime", 0.0)!r}" stopTime="{exp.get("stopTime", 1.0)!r}"'
            f' tolerance="{exp.get("tolerance", 1e-6)!r}" stepSize="{exp.get("stepSize", 1e-3)!r}"/>',
            "  <ModelVariables>"]
    for v in model.variables:
        attrs = [f'name="{v.name}"', f'valueReference="{v.vr}"', f'causality="{v.causality}"',
                 f'variability="{v.variability}"']
        if v.initial:
            attrs.append(f'initial="{v.initial}"')
        attrs.append(f"description={quoteattr(v.description)}")
        out.append(f"    <!-- index {v.vr + 1} -->")
        out.append(f"    <ScalarVariable {' '.join(attrs)}>")
        tattrs = []
        if v.unit:
            tattrs.append(f'unit="{v.unit}"')
            display = v.display_unit or next(iter(units[v.unit].get("display", {})), None)
            if display:
                tattrs.append(f'displayUnit="{display}"')
        if v.start is not None:
            tattrs.append(f'start="{xml_number(v.start, v.type)}"')
        if v.min is not None and v.type != "Boolean":
            tattrs.append(f'min="{xml_number(v.min, v.type)}"')
        if v.max is not None and v.type != "Boolean":
            tattrs.append(f'max="{xml_number(v.max, v.type)}"')
        out.append(f"      <{v.type} {' '.join(tattrs)}/>")
        out.append("    </ScalarVariable>")
    out += ["  </ModelVariables>", "  <ModelStructure>"]
    outputs = [v for v in model.variables if v.causality == "output"]
    if outputs:
        out.append("    <Outputs>")
        # dependencies="": no output depends directly on an input (no direct feed-through).
        out += [f'      <Unknown index="{v.vr + 1}" dependencies=""/>' for v in outputs]
        out.append("    </Outputs>")
    initial = [v for v in model.variables if v.causality in ("output", "calculatedParameter")]
    if initial:
        out.append("    <InitialUnknowns>")
        out += [f'      <Unknown index="{v.vr + 1}"/>' for v in initial]
        out.append("    </InitialUnknowns>")
    out += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(out)


def generate_documentation(model: Model) -> str:
    rows = []
    for v in model.variables:
        start = "" if v.start is None else xml_number(v.start, v.type)
        limits = "" if v.min is None else f"[{xml_number(v.min, v.type)}, {xml_number(v.max, v.type)}]"
        rows.append(f"<tr><td><code>{html.escape(v.name)}</code></td><td>{v.causality}</td><td>{v.type}</td>"
                    f"<td>{html.escape(v.unit or '')}</td><td>{start}</td><td>{limits}</td>"
                    f"<td>{html.escape(v.description)}</td></tr>")
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + model.name + "</title></head><body>\n"
            f"<h1>{model.name} {html.escape(model.version)}</h1>\n<p>{html.escape(model.description)}</p>\n"
            "<p>Part of vsj-cosim. Model equations, errata of the source paper and the interpretation used are "
            "documented in the project's docs/ folder (docs/model.md).</p>\n"
            "<table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n<tr><th>name</th><th>causality</th>"
            "<th>type</th><th>unit</th><th>start</th><th>[min, max]</th><th>description</th></tr>\n"
            + "\n".join(rows) + "\n</table>\n</body></html>\n")


# ---------------------------------------------------------------- toolchain

def fmpy_include_dir() -> Path:
    try:
        import fmpy  # noqa: PLC0415 - only needed at build time
    except ImportError:
        raise BuildError("fmpy is not installed: the FMI 2.0 headers come from it. Run: pip install fmpy") from None
    include = Path(fmpy.__file__).parent / "c-code"
    if not (include / "fmi2Functions.h").is_file():
        raise BuildError(f"fmpy at {include.parent} has no c-code/fmi2Functions.h; reinstall fmpy")
    return include


def find_compiler() -> str:
    explicit = os.environ.get("CC")
    if explicit:
        # An explicit choice that does not work is an error, not a reason to silently use another compiler.
        found = shutil.which(explicit)
        if not found:
            raise BuildError(f"$CC is set to '{explicit}', which is not an executable on PATH. Unset CC or "
                             "point it at a C compiler")
        return found
    for candidate in ("cc", "gcc", "clang"):
        found = shutil.which(candidate)
        if found:
            return found
    raise BuildError("no C compiler found (CC is unset; tried cc, gcc, clang on PATH). Install one, e.g. "
                     "apt-get install gcc, or set CC")


def platform_dir() -> tuple[str, str]:
    if sys.platform.startswith("linux"):
        return "linux64", ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    raise BuildError(f"unsupported build platform {sys.platform}: build_fmu.py targets Linux and macOS")


# ---------------------------------------------------------------- building

def stage_sources(model: Model, dest: Path) -> dict[str, bytes]:
    files: dict[str, bytes] = {}
    for name in ["fmi2_layer.c", "fmi2_layer.h"]:
        files[name] = (COMMON / name).read_bytes()
    for c in model.common:
        for ext in (".c", ".h"):
            files[c + ext] = (COMMON / (c + ext)).read_bytes()
    for path in sorted(model.folder.iterdir()):
        if path.suffix in (".c", ".h"):
            files[path.name] = path.read_bytes()
    files["model_vars.h"] = generate_header(model).encode()
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for name, data in files.items():
        (dest / name).write_bytes(data)
    return files


def compile_binary(model: Model, sources: Path, output: Path, sanitize: bool) -> None:
    cc = find_compiler()
    include = fmpy_include_dir()
    flags = WARN_FLAGS + (SANITIZE_FLAGS if sanitize else RELEASE_FLAGS)
    cmd = [cc, *flags, "-I.", f"-I{include}", "-o", str(output), *model.source_files, "-lm"]
    result = subprocess.run(cmd, cwd=sources, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f"compiling {model.name} failed:\n$ {' '.join(cmd)}\n{result.stdout}{result.stderr}")


def write_fmu(path: Path, entries: dict[str, bytes]) -> None:
    tmp = path.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, entries[name])
    os.replace(tmp, path)


def input_digest(model: Model, files: dict[str, bytes], sanitize: bool) -> str:
    h = hashlib.sha256()
    h.update(Path(__file__).read_bytes())
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name])
    h.update((COMMON / "units.toml").read_bytes())
    h.update((model.folder / "model.toml").read_bytes())
    h.update((fmpy_include_dir() / "fmi2Functions.h").read_bytes())
    version = subprocess.run([find_compiler(), "--version"], capture_output=True, text=True).stdout
    h.update(version.encode() + str(sanitize).encode())
    return h.hexdigest()


def build_model(folder: Path, out_dir: Path, sanitize: bool = False, force: bool = False) -> tuple[Path, bool]:
    """Build one FMU; returns (path, rebuilt)."""
    model = load_model(folder)
    plat, ext = platform_dir()
    work = out_dir / ".work" / model.name
    files = stage_sources(model, work / "sources")
    fmu_path = out_dir / f"{model.name}.fmu"
    stamp = out_dir / f".{model.name}.sha256"
    digest = input_digest(model, files, sanitize)
    if not force and fmu_path.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return fmu_path, False
    binary = work / f"{model.name}{ext}"
    compile_binary(model, work / "sources", binary, sanitize)
    entries = {f"sources/{name}": data for name, data in files.items()}
    entries["modelDescription.xml"] = generate_model_description(model).encode()
    entries["documentation/index.html"] = generate_documentation(model).encode()
    entries[f"binaries/{plat}/{model.name}{ext}"] = binary.read_bytes()
    write_fmu(fmu_path, entries)
    stamp.write_text(digest)
    return fmu_path, True


def model_folders(names: list[str] | None = None) -> list[Path]:
    found = sorted(p for p in SRC.iterdir() if (p / "model.toml").is_file())
    if not names:
        return found
    by_name = {p.name: p for p in found}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise BuildError(f"unknown FMU(s) {missing}; available: {sorted(by_name)}")
    return [by_name[n] for n in names]


def build_all(names: list[str] | None = None, out_dir: Path | None = None, sanitize: bool = False,
              force: bool = False, log=print) -> list[Path]:
    out_dir = out_dir or (SANITIZE_OUT if sanitize else DEFAULT_OUT)
    out_dir.mkdir(parents=True, exist_ok=True)
    built = []
    # Several processes (test workers, parallel sweeps) may build at once: serialize on a lock file.
    with open(out_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        for folder in model_folders(names):
            path, rebuilt = build_model(folder, out_dir, sanitize, force)
            log(f"{'built' if rebuilt else 'up to date'}: {path}")
            built.append(path)
    return built


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="FMUs to build (default: all under fmu_src/)")
    parser.add_argument("--out", type=Path, help="output folder (default build/fmus, or build/fmus-asan)")
    parser.add_argument("--sanitize", action="store_true", help="build with AddressSanitizer and UBSan")
    parser.add_argument("--force", action="store_true", help="rebuild even if the inputs are unchanged")
    args = parser.parse_args(argv)
    try:
        build_all(args.names, args.out, args.sanitize, args.force)
    except BuildError as exc:
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
