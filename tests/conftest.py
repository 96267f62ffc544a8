"""Shared fixtures: the FMUs are built once per test session (incrementally) from fmu_src/."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import build_fmu  # noqa: E402


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """Folder with the built FMUs; VSJ_FMU_DIR points it at another build (the sanitized one)."""
    override = os.environ.get("VSJ_FMU_DIR")
    if override:
        return Path(override)
    return build_fmu.DEFAULT_OUT


def built_fmu(fmu_dir: Path, name: str) -> Path:
    """Path of FMU `name`, built first unless VSJ_FMU_DIR points at a prebuilt folder."""
    if not os.environ.get("VSJ_FMU_DIR"):
        build_fmu.build_all([name], log=lambda _msg: None)
    return fmu_dir / f"{name}.fmu"


@pytest.fixture(scope="session")
def plant_fmu(fmu_dir: Path) -> Path:
    return built_fmu(fmu_dir, "VSJPlant")


THIRD_PARTY_ENGINES = ("ecos", "libcosim", "fmpy-ssp")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "needs_engine(*names): skip unless these co-simulation engines can run here")


def pytest_runtest_setup(item: pytest.Item) -> None:
    """Skip, with the reason, a test whose engine (a parameter named like one, or a needs_engine
    marker) cannot be installed on this machine -- e.g. ECOS without Debian's libtbb12 for a
    non-root user. CI runs as root and installs everything, so there nothing is skipped."""
    from vsj_cosim.engines import unavailable

    callspec = getattr(item, "callspec", None)
    wanted = {v for v in (callspec.params.values() if callspec else ()) if isinstance(v, str)}
    for marker in item.iter_markers("needs_engine"):
        wanted.update(marker.args)
    for engine in sorted(wanted & set(THIRD_PARTY_ENGINES)):
        reason = unavailable(engine)
        if reason:
            pytest.skip(reason)
