"""Shared fixtures: the FMUs are built once per test session (incrementally) from fmu_src/ and extracted
once; the small pythonfmu FMUs of the master tests are built once."""
from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vsj_cosim import fmubuild  # noqa: E402
from fmu_helpers import unzip  # noqa: E402
from pythonfmu_models import FAILER, KEEPER, LAG, WARNER, build_pythonfmu  # noqa: E402


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """Folder with the built FMUs; VSJ_FMU_DIR points it at another build (the sanitized one)."""
    override = os.environ.get("VSJ_FMU_DIR")
    if override:
        return Path(override)
    return fmubuild.default_out()


def built_fmu(fmu_dir: Path, name: str) -> Path:
    """Path of FMU `name`, built first unless VSJ_FMU_DIR points at a prebuilt folder."""
    if not os.environ.get("VSJ_FMU_DIR"):
        fmubuild.build_all([name], log=lambda _msg: None)
    return fmu_dir / f"{name}.fmu"


@pytest.fixture(scope="session", autouse=True)
def own_fmus_built(fmu_dir: Path) -> None:
    """Loading a scenario never builds FMUs (building is an explicit step): build ours once per session."""
    if not os.environ.get("VSJ_FMU_DIR"):
        fmubuild.build_all(log=lambda _msg: None)


@pytest.fixture(scope="session")
def plant_fmu(fmu_dir: Path) -> Path:
    return built_fmu(fmu_dir, "VSJPlant")


@pytest.fixture(scope="session")
def controller_fmu(fmu_dir: Path) -> Path:
    return built_fmu(fmu_dir, "VSJStiffnessController")


@pytest.fixture(scope="session")
def signal_fmu(fmu_dir: Path) -> Path:
    return built_fmu(fmu_dir, "VSJSignal")


@pytest.fixture(scope="session")
def plant_dir(plant_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    """VSJPlant extracted once per session (any number of instances may share it)."""
    return unzip(plant_fmu, tmp_path_factory.mktemp("VSJPlant"))


@pytest.fixture(scope="session")
def controller_dir(controller_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    return unzip(controller_fmu, tmp_path_factory.mktemp("VSJStiffnessController"))


@pytest.fixture(scope="session")
def signal_dir(signal_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    return unzip(signal_fmu, tmp_path_factory.mktemp("VSJSignal"))


def pythonfmu_fixture(source: str, name: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_pythonfmu(source, name, tmp_path_factory.mktemp(f"pythonfmu_{name.lower()}"))


@pytest.fixture(scope="session")
def lag_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """First-order lag y' = (u - y) / tau, exactly discretized over each step (pythonfmu_models.LAG)."""
    return pythonfmu_fixture(LAG, "Lag", tmp_path_factory)


@pytest.fixture(scope="session")
def failer_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """y = t, failing with a logged error once t >= fail_time (pythonfmu_models.FAILER)."""
    return pythonfmu_fixture(FAILER, "Failer", tmp_path_factory)


@pytest.fixture(scope="session")
def warner_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """y = t, logging one warning at t = 0.02 s (pythonfmu_models.WARNER)."""
    return pythonfmu_fixture(WARNER, "Warner", tmp_path_factory)


@pytest.fixture(scope="session")
def keeper_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """y = u, m = n, c = b; its fmi2Reset keeps the inputs the previous run set (pythonfmu_models.KEEPER)."""
    return pythonfmu_fixture(KEEPER, "Keeper", tmp_path_factory)


THIRD_PARTY_ENGINES = ("ecos", "libcosim", "fmpy-ssp")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "needs_engine(*names): skip unless these co-simulation engines can run here")
    # A shell starts a background job (`pytest ... &`) with SIGINT ignored, and a child process inherits that:
    # its Python then keeps ignoring Ctrl-C, and the tests that send one to a `vsj-cosim run` would wait for a
    # run that never hears it. A handler here is reset to the default at exec, so every child hears SIGINT.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_runtest_setup(item: pytest.Item) -> None:
    """Skip, with the reason, a test whose engine (a parameter named like one, or a needs_engine
    marker) cannot be installed on this machine -- e.g. ECOS without Debian's libtbb12 for a
    non-root user. CI runs as root and installs everything, so there nothing is skipped."""
    from vsj_cosim.interop.tools import unavailable

    callspec = getattr(item, "callspec", None)
    wanted = {v for v in (callspec.params.values() if callspec else ()) if isinstance(v, str)}
    for marker in item.iter_markers("needs_engine"):
        wanted.update(marker.args)
    for engine in sorted(wanted & set(THIRD_PARTY_ENGINES)):
        reason = unavailable(engine)
        if reason:
            pytest.skip(reason)
