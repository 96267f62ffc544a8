"""A result set from Python (api/result_set.py, Simulation.run(out=...)): the folder `vsj-cosim run` writes,
file for file and byte for byte (wall times aside), also for a failed run's rows."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import vsj_cosim
from vsj_cosim.cli import main
from vsj_cosim.output.csv_writer import read_csv

# A scenario of one signal FMU, with a figure: small enough to run in a moment, and every output written.
SCENARIO = '''name = "one_sine"
[experiment]
stop_time = 1.0
step = 0.001
[instances.src]
fmu = "VSJSignal"
parameters = { mode = "sine", offset = 1.0, amplitude = 2.0, frequency = 3.0 }
[[plots]]
title = "the sine"
series = ["src.y"]
'''
WALL = re.compile(rb'("wall_time_s": )[0-9.e+-]+|(<td>)[0-9.e+-]+ s \((c|python) loop\)')


def _files(folder: Path) -> dict[str, bytes]:
    """Every file of a result set, wall times masked (the only thing two runs of one scenario differ in)."""
    return {p.name: WALL.sub(rb"\1\2W", p.read_bytes()) for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("engine", ["c", "python"])
def test_run_out_writes_the_cli_result_set(tmp_path, engine):
    path = tmp_path / "one_sine.toml"
    path.write_text(SCENARIO)
    assert main(["run", str(path), "-q", "--format", "csv,mat", "--engine", engine,
                 "--out", str(tmp_path / "cli")]) == 0
    result = vsj_cosim.load(path).run(out=tmp_path / "api", formats=("mat", "csv"), engine=engine)
    cli, api = _files(tmp_path / "cli"), _files(tmp_path / "api")
    assert {"results.csv", "results.mat", "metrics.json", "scenario.resolved.toml", "report.html",
            "vsj-cosim-manifest.json"} < set(cli) and any(n.endswith(".png") for n in cli)
    assert list(api) == list(cli) and api == cli
    time, values, _units = read_csv(tmp_path / "api" / "results.csv")  # the returned result is the file's
    assert np.array_equal(time, result.time) and np.array_equal(values["src.y"], result["src.y"])


def test_a_failed_run_writes_its_rows_then_raises(tmp_path):
    sim = vsj_cosim.load("paper_sine", {"experiment.stop_time": 0.1, "plant.tau_L": 1e9})  # |psi| out of range
    with pytest.raises(vsj_cosim.SimulationError) as failed:
        sim.run(out=tmp_path / "r", plots=False)
    saved = json.loads((tmp_path / "r" / "metrics.json").read_text())
    rows = failed.value.partial.time
    assert saved["status"] == "failed" and saved["error"] and len(rows) >= 1
    time, _values, _units = read_csv(tmp_path / "r" / "results.csv")
    assert np.array_equal(time, rows)


def test_an_unknown_format_is_refused_before_the_run(tmp_path):
    with pytest.raises(ValueError, match="--format 'xls'"):
        vsj_cosim.load("paper_sine", {"experiment.stop_time": 0.01}).run(out=tmp_path / "r", formats=("xls",))
    assert not (tmp_path / "r").exists()
