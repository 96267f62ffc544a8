"""Every benchmark script still imports against today's package: the scripts are run by hand (and
`--write-doc` regenerates the docs from them), so a renamed function would otherwise surface only when
someone next measures (bench/floor imported a plan constant that had moved). ECOS's own script needs the
engine; it is skipped, with the reason, where the engine cannot load."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
NEEDS_ECOS = {"ecos_csv"}


def modules() -> list[str]:
    names = [p.stem for p in BENCH.glob("*.py")] + [f"floor.{p.stem}" for p in (BENCH / "floor").glob("*.py")]
    return sorted(n for n in names if not n.endswith("__init__"))


def ecos_loads() -> bool:
    probe = subprocess.run([sys.executable, "-c", "import ecospy"], capture_output=True)
    return probe.returncode == 0


IMPORT_ALL = """
import importlib, sys, traceback
sys.argv = ["x"]
for name in sys.stdin.read().split():
    try:
        importlib.import_module(name)
    except BaseException as exc:  # SystemExit too: a script that exits on import is as broken
        print(f"{name}: {type(exc).__name__}: {exc}")
"""


def test_bench_scripts_import() -> None:
    names = [n for n in modules() if n not in NEEDS_ECOS or ecos_loads()]
    # one fresh interpreter, from bench/ as the scripts are run: importing must not run a benchmark (each
    # keeps its work under `if __name__ == "__main__"`) and must not fail
    done = subprocess.run([sys.executable, "-c", IMPORT_ALL], cwd=BENCH, input=" ".join(names),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and not done.stdout.strip(), done.stdout + done.stderr[-2000:]
    assert len(names) >= 20  # the glob found the scripts


# The benchmarks behind issue 20's and issue 15's targets, each run at a size that takes seconds: an import
# check did not see bench_whole read a line `-q` no longer prints, nor bench_scaling use a Scenario field that
# moved. Nothing is written to the docs (no --write-doc); the figures are not checked, only that they come out.
SMOKE = [
    ["bench_whole.py", "--rounds", "1", "--stop", "0.05", "--no-ecos"],
    ["bench_scaling.py", "--outputs", "200", "--components", "20"],
    ["bench_sweep.py", "--seeds", "2", "--stop", "0.05", "--rounds", "1"],
]


@pytest.mark.slow
@pytest.mark.parametrize("argv", SMOKE, ids=[a[0] for a in SMOKE])
def test_bench_scripts_run_at_a_small_size(argv: list[str]) -> None:
    done = subprocess.run([sys.executable, str(BENCH / argv[0]), *argv[1:]], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert "Traceback" not in done.stderr


@pytest.mark.slow
@pytest.mark.parametrize("light", [[], ["--light"]], ids=["plants", "light"])
def test_the_pairs_benchmark_runs_at_a_small_size(light: list[str]) -> None:
    if not ecos_loads():
        pytest.skip("ecos (ecospy) does not load here: the pairs benchmark runs it")
    done = subprocess.run([sys.executable, str(BENCH / "bench_scaling.py"), "--pairs", "4", "--pair-stop", "0.01",
                           "--rounds", "1", *light], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert "us/step" in done.stdout
