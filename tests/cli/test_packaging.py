"""The package as a user gets it: a built wheel installs into a fresh venv and, with the source tree gone,
lists and runs the shipped scenarios by name from an unrelated folder; its caches go to the per-user
folder; and `vsj-cosim list` / `--help` load no simulation code."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

from conftest import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
SHIPPED = sorted(p.relative_to(ROOT / "scenarios").with_suffix("").as_posix() for p in (ROOT / "scenarios").rglob("*.toml"))
# Not part of the source distribution: environments, build output, results, caches.
IGNORED = shutil.ignore_patterns(".git", ".venv*", "build", "dist", "results", "*.egg-info", "__pycache__",
                                 ".pytest_cache")


def test_pyproject_lists_every_package_folder():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "vsj_cosim").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    mapped = set(PYPROJECT["tool"]["setuptools"]["package-dir"])
    assert found - listed == set(), "package folders missing from pyproject's packages list"
    assert listed - found - mapped == set(), "pyproject lists packages that do not exist"
    for name, folder in PYPROJECT["tool"]["setuptools"]["package-dir"].items():
        assert (ROOT / folder).is_dir() and name in listed


def _site_packages(python: Path) -> Path:
    out = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                         capture_output=True, text=True, check=True)
    return Path(out.stdout.strip())


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """A wheel built from a copy of the tree, installed into a fresh venv; the copy is deleted again.
    The new venv gets the test venv's dependencies through a plain path line in a .pth file (which does
    not run that folder's own .pth files, so the editable install of this checkout stays invisible)."""
    tmp = tmp_path_factory.mktemp("packaging")
    src, wheels, venv = tmp / "src", tmp / "wheels", tmp / "venv"
    shutil.copytree(ROOT, src, ignore=IGNORED)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w",
                    str(wheels), str(src)], check=True, capture_output=True, cwd=tmp)
    shutil.rmtree(src)
    wheel = next(wheels.glob("vsj_cosim-*.whl"))
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
                    "--no-index", str(wheel)], check=True, capture_output=True)
    (_site_packages(python) / "test_venv_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("VSJ_COSIM_CACHE", "PYTHONPATH", "VSJ_FASTLOOP_DIR",
                                                             "VSJ_UNZIP_CACHE", "VSJ_FMU_DIR")}
    env["XDG_CACHE_HOME"] = str(tmp / "xdg")
    return {"venv": venv, "python": python, "cwd": elsewhere, "env": env, "cache": tmp / "xdg" / "vsj-cosim"}


def _run(inst: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(inst["venv"] / "bin" / "vsj-cosim"), *args], cwd=inst["cwd"], env=inst["env"],
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow  # builds and installs the wheel
def test_the_installed_package_is_the_wheel_not_the_checkout(installed):
    out = subprocess.run([str(installed["python"]), "-c", "import vsj_cosim; print(vsj_cosim.__file__)"],
                         cwd=installed["cwd"], env=installed["env"], capture_output=True, text=True, check=True)
    assert Path(out.stdout.strip()).is_relative_to(installed["venv"]), out.stdout


@pytest.mark.slow  # builds and installs the wheel
def test_wheel_lists_and_runs_the_shipped_scenarios_from_anywhere(installed):
    listed = _run(installed, "list")
    assert listed.returncode == 0, listed.stderr
    names = [line.split()[0] for line in listed.stdout.splitlines()[1:] if line.strip() and not line.startswith("run")]
    assert names == SHIPPED and {"paper_sine", "paper_random", "paper_step", "paper_open_loop", "rated_sine"} <= set(names)
    run = _run(installed, "run", "paper_sine", "--no-plot")
    assert run.returncode == 0, run.stderr
    out = installed["cwd"] / "results" / "paper_sine"
    # the figures of the checkout, unchanged by installing: the same sources and compiler, so the same metrics
    # bit for bit as this checkout's own run
    from vsj_cosim.cli import main  # noqa: PLC0415
    here = installed["cwd"].parent / "checkout_run"
    assert main(["run", "paper_sine", "--no-plot", "--quiet", "--out", str(here)]) == 0
    assert json.loads((out / "metrics.json").read_text())["metrics"] == \
        json.loads((here / "metrics.json").read_text())["metrics"]
    assert {p.name for p in out.iterdir()} >= {"results.csv", "metrics.json", "scenario.resolved.toml"}
    # Builds and caches went to the private per-user cache folder, none into the working folder.
    assert any(installed["cache"].rglob("VSJPlant.fmu")) and any(installed["cache"].rglob("libfastloop-*.so"))
    assert installed["cache"].stat().st_mode & 0o777 == 0o700
    assert sorted(p.name for p in installed["cwd"].iterdir()) == ["results"]


@pytest.mark.parametrize("argv", [["list"], ["--help"]])
def test_list_and_help_import_no_simulation_code(argv):
    code = ("import sys\nfrom vsj_cosim.cli import main\n"
            f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
            "print('\\n'.join(sorted(sys.modules)), file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    modules = set(proc.stderr.split())
    heavy = {"numpy", "matplotlib", "scipy", "dask", "distributed", "fmpy"}
    assert not {m.split(".")[0] for m in modules} & heavy
    ours = {m for m in modules if m.startswith("vsj_cosim.")}
    # the command line, its light helpers, and the names of FMUs (for `build --help`); no loading,
    # stepping, scenario parsing, writing or plotting code
    for pkg in ("vsj_cosim.master.", "vsj_cosim.system.", "vsj_cosim.study.", "vsj_cosim.vsj.",
                "vsj_cosim.fmi.fmus", "vsj_cosim.fmi.slaves", "vsj_cosim.output.plots", "vsj_cosim.interop.ssp"):
        assert not {m for m in ours if m.startswith(pkg)}, pkg
