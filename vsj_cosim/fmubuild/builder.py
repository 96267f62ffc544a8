"""Staging, compiling and zipping one FMU; incremental builds of all of them; the build_fmu.py command.

Builds are incremental (a digest of every input is kept beside each FMU), byte-identical for
identical inputs (fixed zip dates, sorted entries, content-hash GUID) and serialized across processes
by a lock file, because test workers and sweep workers may build at once."""
from __future__ import annotations

import argparse
import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from dataclasses import dataclass
from typing import Callable

from ..resources import cache_dir, fmu_sources
from . import c_header, doc_html, doc_md, fingerprint, spec, toolchain, xml_fmi2, xml_fmi3
from .spec import BuildError, Model

ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_THIS_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class FmiVersion:
    """What differs between an FMI 2.0 and an FMI 3.0 build: the layer's files, the fmpy header that
    must exist, and the modelDescription.xml generator. Everything else is shared."""
    number: int
    layer_files: tuple[str, ...]
    layer_sources: list[str]
    header: str
    generate: Callable[[Model, dict], str]
    build_description: Callable[[Model], str] | None = None  # FMI 3.0: sources/buildDescription.xml


FMI_VERSIONS = {
    2: FmiVersion(2, ("fmi2_layer.c", "fmi2_layer.h"), xml_fmi2.LAYER_SOURCES, "fmi2Functions.h",
                  xml_fmi2.generate_model_description),
    3: FmiVersion(3, ("fmi3_layer.c", "fmi3_layer.h"), xml_fmi3.LAYER_SOURCES, "fmi3Functions.h",
                  xml_fmi3.generate_model_description, xml_fmi3.generate_build_description),
}


def version_spec(number: int) -> FmiVersion:
    if number not in FMI_VERSIONS:
        raise BuildError(f"unsupported FMI version {number!r}; supported: {sorted(FMI_VERSIONS)}")
    return FMI_VERSIONS[number]


def common_dir() -> Path:
    return fmu_sources() / "common"


def default_out(sanitize: bool = False, fmi_version: int = 2) -> Path:
    """The per-user cache folder for builds: fmus/fmi2 (release), fmus/fmi2-asan (sanitizers), and
    fmus/fmi3, fmus/fmi3-asan for FMI 3.0."""
    return cache_dir("fmus", f"fmi{fmi_version}" + ("-asan" if sanitize else ""))


def load_model(folder: Path) -> Model:
    return spec.load_model(folder, common_dir())


def stage_sources(model: Model, dest: Path, version: FmiVersion) -> dict[str, bytes]:
    common = common_dir()
    files: dict[str, bytes] = {}
    for name in ["model_api.h", "fmu_core.c", "fmu_core.h", *version.layer_files]:
        files[name] = (common / name).read_bytes()
    for c in model.common:
        for ext in (".c", ".h"):
            files[c + ext] = (common / (c + ext)).read_bytes()
    for path in sorted(model.folder.iterdir()):
        if path.suffix in (".c", ".h"):
            files[path.name] = path.read_bytes()
    files["model_vars.h"] = c_header.generate_header(model).encode()
    value = fingerprint.fingerprint((model.folder / "model.toml").read_bytes(), files)
    files[fingerprint.HEADER] = fingerprint.generate_header(model, value).encode()
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for name, data in files.items():
        (dest / name).write_bytes(data)
    return files


def compile_binary(model: Model, sources: Path, output: Path, sanitize: bool, version: FmiVersion) -> None:
    cc = toolchain.find_compiler()
    include = toolchain.fmpy_include_dir(version.header)
    flags = toolchain.WARN_FLAGS + (toolchain.SANITIZE_FLAGS if sanitize else toolchain.RELEASE_FLAGS)
    cmd = [cc, *flags, "-I.", f"-I{include}", "-o", str(output), *version.layer_sources,
           *model.model_sources(), "-lm"]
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


def input_digest(model: Model, files: dict[str, bytes], sanitize: bool, version: FmiVersion) -> str:
    h = hashlib.sha256()
    for generator in sorted(_THIS_DIR.glob("*.py")):  # the builder itself is an input
        h.update(generator.read_bytes())
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name])
    h.update((common_dir() / "units.toml").read_bytes())
    h.update((model.folder / "model.toml").read_bytes())
    h.update((toolchain.fmpy_include_dir(version.header) / version.header).read_bytes())
    compiler = subprocess.run([toolchain.find_compiler(), "--version"], capture_output=True, text=True).stdout
    h.update(compiler.encode() + str(sanitize).encode() + f"fmi{version.number}".encode())
    return h.hexdigest()


def build_model(folder: Path, out_dir: Path, sanitize: bool = False, force: bool = False,
                fmi: int = 2) -> tuple[Path, bool]:
    """Build one FMU for FMI version `fmi` (2 or 3); returns (path, rebuilt)."""
    version = version_spec(fmi)
    model = load_model(folder)
    plat, ext = toolchain.platform_dir(version.number)
    work = out_dir / ".work" / model.name
    files = stage_sources(model, work / "sources", version)
    fmu_path = out_dir / f"{model.name}.fmu"
    stamp = out_dir / f".{model.name}.sha256"
    digest = input_digest(model, files, sanitize, version)
    if not force and fmu_path.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return fmu_path, False
    binary = work / f"{model.name}{ext}"
    compile_binary(model, work / "sources", binary, sanitize, version)
    units = spec.load_units(common_dir())
    entries = {f"sources/{name}": data for name, data in files.items()}
    entries["modelDescription.xml"] = version.generate(model, units).encode()
    if version.build_description:
        entries["sources/buildDescription.xml"] = version.build_description(model).encode()
    entries["documentation/index.html"] = doc_html.generate_documentation(model).encode()
    entries[f"binaries/{plat}/{model.name}{ext}"] = binary.read_bytes()
    write_fmu(fmu_path, entries)
    stamp.write_text(digest)
    return fmu_path, True


def model_folders(names: list[str] | None = None) -> list[Path]:
    found = sorted(p for p in fmu_sources().iterdir() if (p / "model.toml").is_file())
    if not names:
        return found
    by_name = {p.name: p for p in found}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise BuildError(f"unknown FMU(s) {missing}; available: {sorted(by_name)}")
    return [by_name[n] for n in names]


def model_names() -> list[str]:
    return [p.name for p in model_folders()]


def build_all(names: list[str] | None = None, out_dir: Path | None = None, sanitize: bool = False,
              force: bool = False, log: Callable[[str], None] = print, fmi_version: int = 2) -> list[Path]:
    """Build the FMUs `names` (default all) as FMI `fmi_version` (2 or 3) co-simulation FMUs."""
    version_spec(fmi_version)  # a clear error for 1, 4, ... before anything is created
    out_dir = out_dir or default_out(sanitize, fmi_version)
    out_dir.mkdir(parents=True, exist_ok=True)
    built = []
    with open(out_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        for folder in model_folders(names):
            path, rebuilt = build_model(folder, out_dir, sanitize, force, fmi_version)
            log(f"{'built' if rebuilt else 'up to date'}: {path}")
            built.append(path)
    return built


def default_docs_dir() -> Path | None:
    """docs/fmus/ of the checkout the sources come from (None for an installed package: no docs/ there)."""
    docs = fmu_sources().parent / "docs"
    return docs / "fmus" if docs.is_dir() else None


def write_docs(folder: Path | None, names: list[str] | None = None, prog: str = "vsj-cosim build") -> int:
    """docs/fmus/<Name>.md for every FMU (vsj_cosim.fmubuild.doc_md); the --docs option of the build commands."""
    if folder is None:
        print(f"{prog}: error: --docs needs a folder here (no docs/ beside the sources): --docs DIR", file=sys.stderr)
        return 2
    try:
        models = [load_model(f) for f in model_folders(names or None)]
    except BuildError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    for path in doc_md.write_docs(models, folder):
        print(f"wrote {path}")
    return 0


def main(argv: list[str] | None = None, prog: str = "build_fmu.py", default_dir: Path | None = None) -> int:
    """The build command; `default_dir` is where FMI 2.0 FMUs go without --out (build_fmu.py: the
    checkout's build/fmus; FMI 3.0 ones go beside it into build/fmus-fmi3)."""
    parser = argparse.ArgumentParser(prog=prog, description="Build the FMI 2.0 (or 3.0) co-simulation FMUs from "
                                     "fmu_src/ with the machine's C compiler.")
    parser.add_argument("names", nargs="*", help="FMUs to build (default: all under fmu_src/)")
    parser.add_argument("--out", type=Path, help="output folder (default: %s)" %
                        (default_dir or "the per-user cache, ~/.cache/vsj-cosim/fmus/fmi2 or fmi3"))
    parser.add_argument("--fmi-version", type=int, choices=sorted(FMI_VERSIONS), default=2,
                        help="FMI version of the FMUs (default 2; 3 builds FMI 3.0 co-simulation FMUs)")
    parser.add_argument("--sanitize", action="store_true", help="build with AddressSanitizer and UBSan")
    parser.add_argument("--force", action="store_true", help="rebuild even if the inputs are unchanged")
    parser.add_argument("--docs", nargs="?", const=default_docs_dir(), type=Path, metavar="DIR",
                        help="instead of building, write one Markdown page per FMU from its model.toml "
                             f"(default: {default_docs_dir() or 'docs/fmus of the checkout'})")
    args = parser.parse_args(argv)
    if args.docs is not None or "--docs" in (argv if argv is not None else sys.argv[1:]):
        return write_docs(args.docs, args.names, prog)
    out = args.out
    if out is None and default_dir is not None:
        out = default_dir if args.fmi_version == 2 else default_dir.with_name(f"{default_dir.name}-fmi3")
        out = out.with_name(out.name + "-asan") if args.sanitize else out
    try:
        build_all(args.names, out, args.sanitize, args.force, fmi_version=args.fmi_version)
    except BuildError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    return 0
