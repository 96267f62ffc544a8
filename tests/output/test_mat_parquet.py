"""results.mat (scipy.io) and results.parquet (pyarrow): the recorded values, their names and units."""
from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.io

from vsj_cosim.cli import main
from vsj_cosim.master.run import Result
from vsj_cosim.output import parquet_writer
from vsj_cosim.output.mat_writer import identifier, write_mat
from vsj_cosim.output.parquet_writer import write_parquet


def result() -> Result:
    n = 101
    t = np.arange(n) * 1e-3
    values = {"plant.psi": np.sin(t) + 1e-17, "plant.gear.phi": np.cos(t), "controller.saturated": t > 0.05,
              "ctrl-2.count": np.arange(n, dtype=np.int32), "time.y": t * 2}
    units = {"plant.psi": "rad", "plant.gear.phi": "rad", "controller.saturated": "", "ctrl-2.count": "",
             "time.y": "N.m"}
    return Result(time=t, values=values, units=units)


def test_matlab_identifiers():
    assert [identifier(n) for n in ("psi", "gear.phi", "2nd", "end", "x" * 70)] == \
        ["psi", "gear_phi", "x2nd", "end_", "x" * 63]


def test_mat_file_holds_structs_units_and_a_from_workspace_matrix(tmp_path):
    r = result()
    write_mat(tmp_path / "results.mat", r)
    m = scipy.io.loadmat(tmp_path / "results.mat", squeeze_me=True, struct_as_record=False)
    assert np.array_equal(m["time"], r.time)
    assert np.array_equal(m["plant"].psi, r.values["plant.psi"])
    assert np.array_equal(m["plant"].gear_phi, r.values["plant.gear.phi"])
    assert np.array_equal(m["controller"].saturated, r.values["controller.saturated"].astype(np.uint8))
    assert np.array_equal(m["ctrl_2"].count, r.values["ctrl-2.count"]) and m["ctrl_2"].count.dtype == np.int32
    assert np.array_equal(m["time_"].y, r.values["time.y"])  # an instance may not shadow `time`
    assert m["units"].plant.psi == "rad" and m["units"].time_.y == "N.m"
    assert list(m["columns"]) == ["time", *r.values] and list(m["column_units"])[:2] == ["s", "rad"]
    assert m["data"].shape == (101, 6)
    assert np.array_equal(m["data"][:, 0], r.time) and np.array_equal(m["data"][:, 1], r.values["plant.psi"])
    raw = scipy.io.loadmat(tmp_path / "results.mat")
    assert raw["time"].shape == (101, 1)  # column vectors, as MATLAB expects signals


def test_parquet_file_holds_columns_with_units(tmp_path):
    import pyarrow.parquet as pq

    r = result()
    write_parquet(tmp_path / "results.parquet", r, "demo")
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.column_names == ["time", *r.values]
    assert np.array_equal(table.column("plant.psi").to_numpy(), r.values["plant.psi"])
    assert table.schema.field("ctrl-2.count").type == "int32"
    assert table.schema.field("controller.saturated").type == "bool"
    assert table.schema.field("plant.psi").metadata == {b"unit": b"rad"}
    assert table.schema.metadata[b"scenario"] == b"demo"


def test_formats_from_the_command_line(tmp_path, capsys):
    assert main(["run", "paper_sine", "--stop-time", "0.2", "--no-plot", "--out", str(tmp_path), "-q",
                 "--format", "mat", "--format", "parquet,csv"]) == 0
    assert {"results.csv", "results.mat", "results.parquet"} <= {p.name for p in tmp_path.iterdir()}
    assert "results.csv, results.mat, results.parquet" in capsys.readouterr().out
    assert main(["run", "paper_sine", "--out", str(tmp_path), "--format", "xlsx"]) == 2
    assert "--format 'xlsx': choose from csv, mat, parquet" in capsys.readouterr().err


def test_parquet_without_pyarrow_exits_2_naming_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow now raises ImportError
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(ImportError, match=r"vsj-cosim\[parquet\]"):
        parquet_writer.require_pyarrow()
    assert main(["run", "paper_sine", "--out", str(tmp_path / "o"), "--format", "parquet"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'vsj-cosim[parquet]'" in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()  # refused before running


def test_mat_file_keeps_string_variables_as_cell_arrays(tmp_path):
    """Issue 25's probe: --format mat with a String variable recorded raised ValueError after stepping (every
    column went into the double matrix `data`). A String is an n x 1 cell array of char in its instance's
    struct; `data`, `columns` and `column_units` hold the numeric signals only."""
    r = result()
    r.values["probe.label"] = np.array([f"row {i}" for i in range(len(r.time))], dtype=object)
    r.units["probe.label"] = ""
    write_mat(tmp_path / "results.mat", r)
    m = scipy.io.loadmat(tmp_path / "results.mat", squeeze_me=True, struct_as_record=False)
    assert list(m["probe"].label) == [f"row {i}" for i in range(len(r.time))]
    assert "probe.label" not in list(m["columns"]) and m["data"].shape == (101, 6)
