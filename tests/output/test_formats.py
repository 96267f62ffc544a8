"""The results formats' registry (output/formats/): one module per format, found without being listed, in
rank order; each writes the file it names; a format defined twice is refused."""
from __future__ import annotations

import gc

import numpy as np
import pytest

from vsj_cosim.output import formats, writers
from vsj_cosim.output.csv_writer import read_csv
from vsj_cosim.output.formats import ResultsFile
from vsj_cosim.result import RunResult


def _result() -> RunResult:
    time = np.arange(4) * 0.5
    return RunResult(time=time, values={"a.x": np.sin(time), "a.n": np.arange(4, dtype=np.int32)},
                     units={"a.x": "rad", "a.n": ""})


def test_the_shipped_formats_are_found_in_rank_order():
    assert writers.formats() == {"csv": "results.csv", "mat": "results.mat", "parquet": "results.parquet"}
    assert writers.parse_formats(["mat,csv"]) == ["csv", "mat"]
    with pytest.raises(ValueError, match="--format 'xls': choose from csv, mat, parquet"):
        writers.parse_formats(["xls"])


def test_each_format_writes_its_own_file_at_the_placed_path(tmp_path):
    placed = []
    files = writers.results_files(lambda name: placed.append(name) or tmp_path / name, ["csv", "mat"], "s")
    assert placed == ["results.csv", "results.mat"]
    result = _result()
    for f in files:
        f.run_ended(result)  # as the run's observer: written when the run ends
    time, values, units = read_csv(tmp_path / "results.csv")
    assert np.array_equal(time, result.time) and np.array_equal(values["a.x"], result.values["a.x"])
    assert units["a.x"] == "rad" and (tmp_path / "results.mat").stat().st_size > 0


def test_a_run_without_a_result_leaves_no_file(tmp_path):
    (f,) = writers.results_files(lambda name: tmp_path / name, ["csv"])
    f.run_ended(None)
    assert not list(tmp_path.iterdir())


def test_a_new_format_is_one_class_and_a_name_taken_twice_is_refused(tmp_path):
    formats.registry.cache_clear()
    f = None
    try:
        class Lines(ResultsFile):
            format, file, rank = "lines", "results.txt", 15  # between mat (10) and parquet (20)

            def write(self, result, progress):
                self.path.write_text("\n".join(result.values) + "\n")

        assert list(writers.formats()) == ["csv", "mat", "lines", "parquet"]
        (f,) = writers.results_files(lambda name: tmp_path / name, ["lines"])
        f.finish(_result())
        assert (tmp_path / "results.txt").read_text() == "a.x\na.n\n"
        formats.registry.cache_clear()

        class Again(ResultsFile):
            format, file = "csv", "other.csv"

        with pytest.raises(RuntimeError, match="format 'csv' is defined twice"):
            formats.registry()
    finally:
        Lines = Again = f = None  # noqa: F841 - the classes go, and with them their registration
        gc.collect()
        formats.registry.cache_clear()
    assert list(writers.formats()) == ["csv", "mat", "parquet"]
