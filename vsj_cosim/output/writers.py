"""The result formats of `vsj-cosim run --format` (and OutputOptions.formats): the registry of
vsj_cosim.output.formats, one module per format (csv: results.csv, vsj_cosim.output.csv_writer; mat:
results.mat for MATLAB/Simulink, vsj_cosim.output.mat_writer via scipy; parquet: results.parquet,
vsj_cosim.output.parquet_writer via pyarrow, the extra `parquet`). Each writer's library is imported only
when its format is written.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from .formats import ResultsFile, registry


def formats() -> dict[str, str]:
    """--format name -> the file it writes, in the registry's order."""
    return {name: cls.file for name, cls in registry().items()}


def parse_formats(values: list[str] | None) -> list[str]:
    """`--format mat --format csv` or `--format mat,csv` -> ["csv", "mat"] (in the registry's order, once each).
    Raises ValueError naming an unknown format."""
    known = formats()
    out: list[str] = []
    for value in values or ["csv"]:
        for name in (v.strip().lower() for v in value.split(",")):
            if name not in known:
                raise ValueError(f"--format {name!r}: choose from {', '.join(known)} (several allowed: "
                                 "--format csv,mat)")
            if name not in out:
                out.append(name)
    return [name for name in known if name in out]


def check_available(names: list[str]) -> None:
    """Before a run: raises ImportError (with the extra to install) for a format that cannot be written."""
    for name in names:
        registry()[name].check_available()


def results_files(place: Callable[[str], Path], names: list[str] | tuple[str, ...],
                  scenario_name: str = "") -> list[ResultsFile]:
    """One ResultsFile per format asked for, each at place(its file name) (a checked path of the result set)."""
    table = registry()
    return [table[name](place(table[name].file), scenario_name) for name in names]
