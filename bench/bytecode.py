"""The package's modules compiled to bytecode before a benchmark times fresh processes.

An installed wheel has them (pip compiles at install), and Python writes them on a module's first import,
unless PYTHONDONTWRITEBYTECODE is set, as it is on the machine these figures come from: an editable
checkout then compiles about 60 modules from source in every process, about 0.13 s of each `vsj-cosim run`
(0.39 s against 0.26 s for a 10-step run). The benchmarks time what an installation does.
"""
from __future__ import annotations

import compileall
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "vsj_cosim"
NOTE = "the package imported from bytecode, as installed (bench/bytecode.py)"


def compile_package() -> None:
    """__pycache__/ beside every module of the checkout (ignored by git), whatever PYTHONDONTWRITEBYTECODE says."""
    compileall.compile_dir(str(PACKAGE), quiet=1)
