"""`vsj-cosim run X.fmu [--inputs in.csv] [--set var=value] [--stop-time ..] [--step ..]`: one FMU, no scenario
file, its DefaultExperiment, every output recorded, like `fmpy simulate`."""
from __future__ import annotations

import csv
import json

import numpy as np
from fmpy import simulate_fmu

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from vsj_cosim.cli import main


def test_run_an_fmu_alone_with_inputs_and_set(tmp_path, probe, capsys):
    (tmp_path / "in.csv").write_text("time,u_real,u_int\n0,0,1\n1,2,5\n")
    out = tmp_path / "out"
    rc = main(["run", str(probe), "--inputs", str(tmp_path / "in.csv"), "--set", "terminate_time=0.75",
               "--step", "0.05", "--no-plot", "--out", str(out)])
    assert rc == 0
    said = capsys.readouterr().out
    assert "start_time = 0 s from the DefaultExperiment of Probe" in said
    assert "stop_time = 1 s from the DefaultExperiment of Probe" in said
    rows = list(csv.reader((out / "results.csv").open()))
    names = [h.rsplit(" [", 1)[0] for h in rows[0]]
    values = {n: [r[j] for r in rows[1:]] for j, n in enumerate(names)}
    assert set(values.pop("Probe.y_str")) == {""}  # a String output, recorded (the input is not driven)
    values = {n: np.array(v, dtype=float) for n, v in values.items()}
    t = values.pop("time")
    sig = np.array([(0.0, 0.0, 1), (1.0, 2.0, 5)], dtype=[("time", float), ("u_real", float), ("u_int", np.int32)])
    ref = simulate_fmu(str(probe), output_interval=0.05, input=sig, start_values={"terminate_time": 0.75})
    assert sorted(values) == ["Probe.ramp", "Probe.y_bool", "Probe.y_int", "Probe.y_real"]
    np.testing.assert_allclose(t, ref["time"], rtol=1e-12)
    np.testing.assert_allclose(values["Probe.y_real"], ref["y_real"], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(values["Probe.y_int"], ref["y_int"])
    info = json.loads((out / "metrics.json").read_text())
    assert info["status"] == "terminated" and info["ended_by"] == "Probe" and abs(info["ended_at"] - 0.75) < 1e-12


def test_a_bad_input_table_is_exit_2_naming_file_row_and_column(tmp_path, probe, capsys):
    (tmp_path / "in.csv").write_text("time,u_real\n0,1\n0.5,x\n")
    assert main(["run", str(probe), "--inputs", str(tmp_path / "in.csv"), "--no-plot",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "in.csv" in err and "row 3, column 2 ('u_real')" in err and "Traceback" not in err


def test_a_stop_time_or_step_the_fmu_does_not_declare_names_no_folder_of_its_own(tmp_path, monkeypatch, capsys):
    """Lag1's DefaultExperiment declares stopTime but no stepSize: `--step` is what the run needs, so the run
    goes to results/Lag1/; a --stop-time, which changes the declared one, still names its own folder."""
    import xml.etree.ElementTree as ET
    import zipfile

    from fmus_src.testfmus import build_test_fmu
    lag1 = build_test_fmu("Lag1", tmp_path / "fmu")
    de = ET.fromstring(zipfile.ZipFile(lag1).read("modelDescription.xml")).find("DefaultExperiment")
    assert de.get("stepSize") is None and de.get("stopTime") is not None  # the case this test is about
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(lag1), "--step", "0.01", "--no-plot", "-q"]) == 0
    assert [p.name for p in (tmp_path / "results").iterdir()] == ["Lag1"]
    capsys.readouterr()
    assert main(["run", str(lag1), "--step", "0.01", "--stop-time", "0.5", "--no-plot"]) == 0
    out = capsys.readouterr().out
    (hashed,) = [p for p in (tmp_path / "results").iterdir() if p.name != "Lag1"]
    assert hashed.name.startswith("Lag1-") and f"output: results/{hashed.name}/" in out
