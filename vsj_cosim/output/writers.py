"""The result formats of `vsj-cosim run --format`: which file each writes and whether it can be written.

csv (default, always): results.csv, vsj_cosim.output.csv_writer; mat: results.mat for MATLAB/Simulink,
vsj_cosim.output.mat_writer (scipy); parquet: results.parquet, vsj_cosim.output.parquet_writer
(pyarrow, the extra `parquet`). Each writer is imported only when its format is asked for.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from ..master.run import Result

FORMATS = {"csv": "results.csv", "mat": "results.mat", "parquet": "results.parquet"}


def parse_formats(values: list[str] | None) -> list[str]:
    """`--format mat --format csv` or `--format mat,csv` -> ["csv", "mat"] (in FORMATS' order, once each).
    Raises ValueError naming an unknown format."""
    out: list[str] = []
    for value in values or ["csv"]:
        for name in (v.strip().lower() for v in value.split(",")):
            if name not in FORMATS:
                raise ValueError(f"--format {name!r}: choose from {', '.join(FORMATS)} (several allowed: "
                                 "--format csv,mat)")
            if name not in out:
                out.append(name)
    return [name for name in FORMATS if name in out]


def check_available(formats: list[str]) -> None:
    """Before a run: raises ImportError (with the extra to install) for a format that cannot be written."""
    if "parquet" in formats:
        from .parquet_writer import require_pyarrow  # noqa: PLC0415

        require_pyarrow()


def write_results(place: Callable[[str], Path], result: Result, formats: list[str], scenario_name: str = "",
                  progress: Callable[[float], None] | None = None, csv_stream=None) -> list[str]:
    """Every asked-for results file, each at place(file name) (a checked path of the result set); returns the
    file names. progress: the CSV's rows; csv_stream: the csv_writer.StreamingCsv that wrote results.csv
    during the run (its path was placed when it was opened), to finish."""
    names = []
    for fmt in formats:
        if fmt == "csv" and csv_stream is not None:
            csv_stream.finish(result, progress)
        elif fmt == "csv":
            from .csv_writer import write_csv  # noqa: PLC0415

            write_csv(place(FORMATS[fmt]), result, progress)
        elif fmt == "mat":
            from .mat_writer import write_mat  # noqa: PLC0415

            write_mat(place(FORMATS[fmt]), result)
        else:
            from .parquet_writer import write_parquet  # noqa: PLC0415

            write_parquet(place(FORMATS[fmt]), result, scenario_name)
        names.append(FORMATS[fmt])
    return names
