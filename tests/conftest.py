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
