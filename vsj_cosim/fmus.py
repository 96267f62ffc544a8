"""Locating FMUs named in scenario files, building ours on demand, and reading model descriptions."""
from __future__ import annotations

import functools
import importlib.util
import io
import subprocess
import sys
from contextlib import redirect_stdout
from pathlib import Path

import fmpy
from fmpy.model_description import ModelDescription

from . import repo_root


def own_fmu_names() -> list[str]:
    """FMUs this repository can build: folders of fmu_src/ holding a model.toml."""
    src = repo_root() / "fmu_src"
    if not src.is_dir():
        return []
    return sorted(p.name for p in src.iterdir() if (p / "model.toml").is_file())


def _build_module():
    """Import build_fmu.py from the repository root (it is a script, not part of the package)."""
    path = repo_root() / "build_fmu.py"
    if "build_fmu" in sys.modules:
        return sys.modules["build_fmu"]
    spec = importlib.util.spec_from_file_location("build_fmu", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["build_fmu"] = module
    spec.loader.exec_module(module)
    return module


class BuildFailed(Exception):
    """Compiling one of our FMUs failed (compiler output in the message)."""


def build(names: list[str] | None = None, force: bool = False, log=print) -> list[Path]:
    """Build our FMUs (incremental: up-to-date ones are left alone) via build_fmu.build_all."""
    module = _build_module()
    try:
        return module.build_all(names, force=force, log=log)
    except module.BuildError as exc:
        raise BuildFailed(str(exc)) from None
    except subprocess.CalledProcessError as exc:
        detail = (exc.stderr or b"").decode(errors="replace") if isinstance(exc.stderr, bytes) else (exc.stderr or "")
        raise BuildFailed(f"{' '.join(map(str, exc.cmd))} failed:\n{detail}") from None


def own_fmu_path(name: str) -> Path:
    return _build_module().DEFAULT_OUT / f"{name}.fmu"


def resolve_fmu(value: str, scenario_path: Path) -> Path:
    """`fmu = "VSJPlant"` -> our build; a value ending in .fmu -> a path relative to the scenario file."""
    if value.endswith(".fmu"):
        p = Path(value)
        return (p if p.is_absolute() else scenario_path.parent / p).resolve()
    return own_fmu_path(value)


def ensure_built(names: list[str], log=lambda _msg: None) -> None:
    if names:
        build(sorted(set(names)), log=log)


@functools.lru_cache(maxsize=64)
def _read(path: str, mtime: float) -> ModelDescription:
    # fmpy prints validation chatter for some FMUs; keep the CLI output clean.
    with redirect_stdout(io.StringIO()):
        return fmpy.read_model_description(path, validate=False)


def model_description(path: Path) -> ModelDescription:
    return _read(str(path), path.stat().st_mtime)
