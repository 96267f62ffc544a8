"""Every benchmark script still imports against today's package: the scripts are run by hand (and
`--write-doc` regenerates the docs from them), so a renamed function would otherwise surface only when
someone next measures (bench/floor imported a plan constant that had moved). ECOS's own script needs the
engine; it is skipped, with the reason, where the engine cannot load."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
