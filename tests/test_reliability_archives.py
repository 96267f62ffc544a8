"""Issue 14, defect 10: an SSP component's `source` must resolve inside the package (its native code is
loaded), and archives (.ssp, .fmu) are size-checked before anything is extracted (zip bombs), into the
private per-user cache."""
from __future__ import annotations

import os
import stat
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT
from vsj_cosim.cli import main
from vsj_cosim.fmi import fmus
from vsj_cosim.interop import ssp as ssp_mod
from vsj_cosim.interop.ssp import write_ssp
from vsj_cosim.resources import cache_dir
from vsj_cosim.system.scenario import load_scenario


@pytest.fixture(scope="module")
def package(tmp_path_factory) -> Path:
    sc = load_scenario(ROOT / "scenarios" / "paper_open_loop.toml", ["experiment.stop_time=0.01"])
    return write_ssp(sc, tmp_path_factory.mktemp("ssp") / "open.ssp")


def rewrite(src: Path, dst: Path, edit=lambda name, data: data, extra: dict | None = None) -> Path:
    """A copy of the package with each member passed through edit(name, bytes), plus extra members."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, edit(info.filename, zin.read(info.filename)))
        for name, data in (extra or {}).items():
            zout.writestr(name, data)
    return dst


def first_source(package: Path) -> str:
    with zipfile.ZipFile(package) as zf:
        ssd = zf.read("SystemStructure.ssd").decode()
    return ssd.split('source="', 1)[1].split('"', 1)[0]


def run_cli(capsys, *args: str) -> tuple[int, str]:
    code = main(list(args))
    return code, capsys.readouterr().err


@pytest.mark.parametrize("kind", ["absolute", "dotdot", "dotdot inside", "uri"])
def test_a_component_source_outside_the_package_is_refused(capsys, tmp_path, package, kind):
    src = first_source(package)
    evil_fmu = tmp_path / "evil.fmu"  # a loadable FMU outside the package: before the fix it was run
    with zipfile.ZipFile(package) as zf:
        evil_fmu.write_bytes(zf.read(src))
    up = "../" * 40 + str(evil_fmu).lstrip("/")
    bad = {"absolute": str(evil_fmu), "dotdot": up, "dotdot inside": "resources/" + up,
           "uri": f"file://{evil_fmu}"}[kind]
    evil = rewrite(package, tmp_path / "evil.ssp",
                   lambda name, data: data.replace(f'source="{src}"'.encode(), f'source="{bad}"'.encode()))
    code, err = run_cli(capsys, "validate", str(evil))
    assert code == 2 and "Traceback" not in err and err.count("\n") == 1, err
    assert "ssd:Component" in err and repr(bad) in err, err


def test_a_link_out_of_an_unpacked_package_is_refused(capsys, tmp_path, package):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(package) as zf:
        zf.extractall(folder)
    src = first_source(package)
    outside = tmp_path / "outside.fmu"
    (folder / src).rename(outside)
    os.symlink(outside, folder / src)
    from vsj_cosim.errors import ScenarioError

    with pytest.raises(ScenarioError, match="resolves outside the package"):
        ssp_mod.component_source(package, folder, "x", src)


def test_a_zip_bomb_is_refused_before_extraction(capsys, tmp_path, package, monkeypatch):
    monkeypatch.setattr(fmus, "ARCHIVE_MAX_BYTES", 50 * 2 ** 20)
    bomb = rewrite(package, tmp_path / "bomb.ssp", extra={"resources/zeros.bin": b"\0" * (60 * 2 ** 20)})
    assert bomb.stat().st_size < 2 * 2 ** 20  # 60 MiB of zeros compress to about 60 KiB
    code, err = run_cli(capsys, "validate", str(bomb))
    assert code == 2 and "more than the limit" in err and "Traceback" not in err, err
    many = rewrite(package, tmp_path / "many.ssp", extra={f"resources/f{i}": b"" for i in range(30)})
    monkeypatch.setattr(fmus, "ARCHIVE_MAX_MEMBERS", 20)
    code, err = run_cli(capsys, "validate", str(many))
    assert code == 2 and "files, more than the limit" in err, err


def test_an_fmu_bomb_is_refused_before_extraction(tmp_path, monkeypatch):
    fmu = fmus.own_fmu_path("VSJSignal")
    bomb = rewrite(fmu, tmp_path / "Bomb.fmu", extra={"resources/zeros.bin": b"\0" * (60 * 2 ** 20)})
    monkeypatch.setattr(fmus, "ARCHIVE_MAX_BYTES", 50 * 2 ** 20)
    monkeypatch.setenv(fmus.UNZIP_CACHE_ENV, str(tmp_path / "cache"))
    from vsj_cosim.errors import ScenarioError

    with pytest.raises(ScenarioError, match="more than the limit"):
        fmus.unzipped(bomb)
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").iterdir())


def test_ssp_packages_are_extracted_into_the_private_cache(package):
    root = ssp_mod.extract_dir(package)
    cache = cache_dir()  # $VSJ_COSIM_CACHE, or the per-user default
    assert root.is_relative_to(cache) and (root / "SystemStructure.ssd").is_file()
    assert stat.S_IMODE(root.parent.stat().st_mode) == 0o700


@pytest.mark.parametrize("ident", ["../../outside/VSJSignal", "/tmp/VSJSignal", "VSJ Signal", ""])
def test_a_model_identifier_that_is_not_a_c_name_is_refused(capsys, tmp_path, ident):
    """Issue 25's probe: a modelIdentifier with ../ or an absolute path made fmpy load a library from outside
    the FMU archive (an FMU with no binary at all ran). Refused when the model description is read, before
    anything is extracted or loaded, naming the file and the key."""
    fmu = fmus.own_fmu_path("VSJSignal")

    def edit(name: str, data: bytes) -> bytes:
        return data.replace(b'modelIdentifier="VSJSignal"', f'modelIdentifier="{ident}"'.encode()) \
            if name == "modelDescription.xml" else data

    bad = rewrite(fmu, tmp_path / "Bad.fmu", edit)
    code, err = run_cli(capsys, "run", str(bad), "--no-plot", "--out", str(tmp_path / "out"))
    assert code == 2 and "modelIdentifier" in err and "Bad.fmu" in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()
