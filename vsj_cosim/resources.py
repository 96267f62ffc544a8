"""Where the package finds its data and keeps its caches.

The FMU sources (fmu_src/) and the shipped scenarios (scenarios/) live at the top of the repository and
are installed as the package-data packages `vsj_cosim.fmu_src` and `vsj_cosim.scenarios`
(pyproject.toml maps them); a source checkout that is not installed finds them beside the package.
Builds and caches go to a per-user folder, $XDG_CACHE_HOME/vsj-cosim (default ~/.cache/vsj-cosim),
created private (0700) because other users could otherwise plant binaries that we load."""
from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

CACHE_ENV = "VSJ_COSIM_CACHE"


def _data_dir(package: str, folder: str) -> Path:
    try:
        found = Path(str(importlib.resources.files(package)))
    except ModuleNotFoundError:
        found = Path(__file__).resolve().parents[1] / folder
    if not found.is_dir():
        raise FileNotFoundError(f"the package data folder {folder}/ is missing (looked for {found}); reinstall "
                                "vsj-cosim")
    return found


def fmu_sources() -> Path:
    """fmu_src/: one folder per FMU (model.toml + model.c) and common/."""
    return _data_dir("vsj_cosim.fmu_src", "fmu_src")


def shipped_scenarios() -> Path:
    return _data_dir("vsj_cosim.scenarios", "scenarios")


def shipped_scenario_names() -> list[str]:
    """The shipped scenarios by the names `run` takes: 'paper_sine', 'robustness/mismatch_sine' (sub-folders too)."""
    root = shipped_scenarios()
    return sorted(q.relative_to(root).with_suffix("").as_posix() for q in root.rglob("*.toml"))


def cache_dir(*parts: str) -> Path:
    """A folder in the per-user cache ($VSJ_COSIM_CACHE overrides it, for tests and parallel checkouts).
    Every folder from the cache root down is created 0700 and must belong to this user."""
    override = os.environ.get(CACHE_ENV)
    if override:
        root = Path(override)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = (Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache") / "vsj-cosim"
    path = root
    _private_dir(path)
    for part in parts:
        path = path / part
        _private_dir(path)
    return path


def _private_dir(path: Path) -> None:
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = path.stat()
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise PermissionError(f"cache folder {path} belongs to another user; set {CACHE_ENV} to a folder of yours")
    if st.st_mode & 0o077:
        os.chmod(path, 0o700)
