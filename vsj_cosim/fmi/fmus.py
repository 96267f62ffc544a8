"""Locating FMUs named in scenario files, building ours on demand, reading model descriptions, and
the persistent cache of extracted FMUs."""
from __future__ import annotations

import functools
import hashlib
import io
import os
import re
import shutil
import subprocess
import tempfile
import zipfile
from contextlib import redirect_stdout
from pathlib import Path
from typing import Callable

import fmpy
from fmpy.model_description import ModelDescription

from .. import fmubuild
from ..errors import BuildFailed, ScenarioError
from ..resources import cache_dir


def own_fmu_names() -> list[str]:
    """FMUs this package can build: folders of fmu_src/ holding a model.toml."""
    return fmubuild.model_names()


@functools.lru_cache(maxsize=16)
def own_fmu_needs(name: str) -> dict[str, dict[int, tuple[str, ...]]]:
    """What our FMU `name` declares in its model.toml about the inputs a setting reads as measurements:
    Enumeration parameter -> item value -> the inputs that item `needs` (only items that need some)."""
    model = fmubuild.load_model(next(f for f in fmubuild.model_folders([name])))
    out: dict[str, dict[int, tuple[str, ...]]] = {}
    for var in model.variables:
        if var.causality == "parameter" and var.enum is not None:
            needs = {item.value: item.needs for item in var.enum.items if item.needs}
            if needs:
                out[var.name] = needs
    return out


@functools.lru_cache(maxsize=16)
def own_fmu_summary(name: str) -> list[str]:
    """The parameters our FMU `name` asks every run to state with their values ([model].summary)."""
    return list(fmubuild.load_model(next(f for f in fmubuild.model_folders([name]))).summary)


def build(names: list[str] | None = None, force: bool = False, log: Callable[[str], None] = print,
          fmi_version: int = 2) -> list[Path]:
    """Build our FMUs as FMI `fmi_version` FMUs into the per-user cache (incremental: up-to-date ones
    are left alone)."""
    try:
        return fmubuild.build_all(names, force=force, log=log, fmi_version=fmi_version)
    except fmubuild.BuildError as exc:
        raise BuildFailed(str(exc)) from None
    except subprocess.CalledProcessError as exc:
        detail = (exc.stderr or b"").decode(errors="replace") if isinstance(exc.stderr, bytes) else (exc.stderr or "")
        raise BuildFailed(f"{' '.join(map(str, exc.cmd))} failed:\n{detail}") from None


def own_fmu_path(name: str, fmi_version: int = 2) -> Path:
    return fmubuild.default_out(fmi_version=fmi_version) / f"{name}.fmu"


def resolve_fmu(value: str, scenario_path: Path) -> Path:
    """`fmu = "VSJPlant"` -> our build; a value ending in .fmu -> a path relative to the scenario file."""
    if value.endswith(".fmu"):
        p = Path(value)
        return (p if p.is_absolute() else scenario_path.parent / p).resolve()
    return own_fmu_path(value)


def ensure_built(names: list[str], log: Callable[[str], None] = lambda _msg: None, fmi_version: int = 2) -> None:
    if names:
        build(sorted(set(names)), log=log, fmi_version=fmi_version)


# The FMI standards make modelIdentifier a C identifier: it prefixes the function names and names the binary.
# fmpy joins it to the binaries folder as it stands, so "../x" or "/abs/x" would load a library from outside
# the archive the user named.
_MODEL_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@functools.lru_cache(maxsize=64)
def _read(path: str, mtime_ns: int, size: int) -> ModelDescription:
    # fmpy prints validation chatter for some FMUs; keep the CLI output clean.
    with redirect_stdout(io.StringIO()):
        md = fmpy.read_model_description(path, validate=False)
    for kind in ("coSimulation", "modelExchange"):
        interface = getattr(md, kind, None)
        ident = getattr(interface, "modelIdentifier", None) if interface is not None else None
        if ident is not None and not _MODEL_IDENTIFIER.fullmatch(ident):
            raise ScenarioError(Path(path), f"modelDescription.xml {kind} modelIdentifier",
                                f"{ident!r} is not a C identifier (letters, digits, _): the FMU's binary is "
                                "named by it and must lie inside the archive; not loaded")
    return md


def missing_binary(fmu: Path, interface: str = "CS") -> str:
    """Why the FMU cannot be loaded on this platform through `interface` ("CS" co-simulation, "ME" model
    exchange; "" if it can): fmpy loads binaries/<platform>/<modelIdentifier><extension> of that interface
    (FMI 3.0: the platform tuple, e.g. x86_64-linux; FMI 1.0/2.0: e.g. linux64), so an archive without that
    member would fail only when instantiated, with fmpy's traceback (issue 25). Read from the zip's directory,
    nothing extracted."""
    md = model_description(fmu)
    iface = md.modelExchange if interface == "ME" else md.coSimulation
    if iface is None or not zipfile.is_zipfile(fmu):
        return ""
    folder = fmpy.platform_tuple if md.fmiVersion.startswith("3") else fmpy.platform
    member = f"binaries/{folder}/{iface.modelIdentifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
    if member in names:
        return ""
    have = sorted({n.split("/")[1] for n in names
                   if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
    return (f"no binary for this platform: the archive has no {member}"
            f" ({'it has binaries for ' + ', '.join(have) if have else 'it has no binaries at all'});"
            " it cannot be run here")


def model_description(path: Path) -> ModelDescription:
    """The parsed model description, cached per process by (path, mtime, size): a rebuilt FMU is re-read.
    Callers must not modify the returned object (it is shared)."""
    st = Path(path).stat()
    return _read(str(path), st.st_mtime_ns, st.st_size)


# ------------------------------------------------------------------------------ extracted FMU cache
# Extracting an FMU and deleting the folder again cost about 3 ms per FMU and run. Each FMU is
# therefore extracted once into a folder named by the SHA-256 of the .fmu file's bytes: a changed
# FMU has a new hash and so a new folder, and a folder is never modified once it is in place.

UNZIP_CACHE_ENV = "VSJ_UNZIP_CACHE"


@functools.lru_cache(maxsize=256)
def _content_hash(path: str, mtime_ns: int, size: int) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def content_hash(fmu: Path) -> str:
    """SHA-256 of the file's bytes (hashed once per process per (path, mtime, size))."""
    st = Path(fmu).stat()
    return _content_hash(str(fmu), st.st_mtime_ns, st.st_size)


def unzip_cache_dir(fmu: Path) -> Path:
    """$VSJ_UNZIP_CACHE if set, else unzipped/ in the per-user cache (private: we load its binaries)."""
    override = os.environ.get(UNZIP_CACHE_ENV)
    if override:
        return Path(override)
    return cache_dir("unzipped")


_UNZIPPED: dict[tuple[str, int, int, str | None], Path] = {}  # (path, mtime, size, $VSJ_UNZIP_CACHE) -> folder


def unzipped(fmu: Path) -> Path:
    """The folder holding the extracted FMU, extracted now if it is not in the cache yet.

    Safe for concurrent processes: each extracts into its own temporary folder beside the cache
    entry and renames it into place atomically; a process that loses the race uses the winner's."""
    st = os.stat(fmu)
    key = (str(fmu), st.st_mtime_ns, st.st_size, os.environ.get(UNZIP_CACHE_ENV))
    known = _UNZIPPED.get(key)
    if known is not None and known.is_dir():  # still there (the cache may have been deleted)
        return known
    fmu = Path(fmu)
    cache = unzip_cache_dir(fmu)
    target = cache / _content_hash(*key[:3])
    if not target.is_dir():
        _extract_into(fmu, cache, target)
    _UNZIPPED[key] = target
    return target


# Archives (.fmu, .ssp) are checked before anything is extracted: a zip bomb declares its sizes in the
# central directory, and zipfile never inflates a member past the size declared there.
ARCHIVE_MAX_BYTES = 4 * 2 ** 30   # total uncompressed size
ARCHIVE_MAX_MEMBERS = 20_000
NAME_MAX = 255  # bytes of one path component (Linux, macOS, Windows' NTFS in UTF-16 units)


def check_archive(path: Path, max_bytes: int | None = None, max_members: int | None = None) -> None:
    """ScenarioError (naming the file) for a zip that is not one, holds too many members or unpacks to
    more than max_bytes, or has a member whose name leaves the folder it is extracted into."""
    try:
        with zipfile.ZipFile(path) as zf:
            members = zf.infolist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise ScenarioError(path, "", f"not a readable zip archive: {exc}") from None
    max_bytes = ARCHIVE_MAX_BYTES if max_bytes is None else max_bytes
    max_members = ARCHIVE_MAX_MEMBERS if max_members is None else max_members
    if len(members) > max_members:
        raise ScenarioError(path, "", f"the archive holds {len(members)} files, more than the limit of {max_members}")
    total = sum(m.file_size for m in members)
    if total > max_bytes:
        raise ScenarioError(path, "", f"the archive unpacks to {total / 2 ** 20:.0f} MiB, more than the limit of "
                            f"{max_bytes / 2 ** 20:.0f} MiB")
    for m in members:
        name = m.filename.replace("\\", "/")
        if name.startswith("/") or ".." in name.split("/") or "\0" in name:
            raise ScenarioError(path, "", f"the archive member {m.filename!r} would leave the folder it is "
                                "extracted into")
        # a name no file system here can hold (found by tests/fuzz/identifier_fuzz.py: a 300-character
        # modelIdentifier names a 303-byte binary, and extracting it was an OSError traceback)
        if any(len(part.encode()) > NAME_MAX for part in name.split("/")):
            raise ScenarioError(path, "", f"the archive member {m.filename[:80]!r}... has a name longer than "
                                f"{NAME_MAX} bytes, which cannot be extracted")


def _extract_into(fmu: Path, cache: Path, target: Path) -> None:
    check_archive(fmu)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name[:16]}.", dir=cache))
    try:
        try:
            fmpy.extract(str(fmu), unzipdir=str(tmp))
        except OSError as exc:  # e.g. a full disk: the archive's file named, not a traceback
            raise ScenarioError(fmu, "", f"cannot be extracted into {cache}: {exc.strerror or exc}") from None
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; the content is not secret
        try:
            os.rename(tmp, target)
        except OSError:
            if not target.is_dir():  # not a lost race: a real failure
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
