"""docs/other_fmus.md's worked example runs as printed: our plant copied out of the cache (`info --path`), run
alone with the doc's input table, lands in results/VSJPlant/ and agrees with fmpy.simulate_fmu on the same
table; the rows the doc prints around the step are the run's; the doc's scenario file runs too."""
from __future__ import annotations

import csv
import re
import shutil
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from vsj_cosim.cli import main

DOC = Path(__file__).resolve().parents[2] / "docs" / "other_fmus.md"


def blocks() -> list[str]:
    return re.findall(r"```(?:toml)?\n(.*?)```", DOC.read_text(), re.S)


def read(path: Path) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(path.open()))
    return [c.split(" [")[0] for c in rows[0]], np.array(rows[1:], dtype=float)


def test_the_worked_example_runs_as_printed(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["info", "VSJPlant", "--path"]) == 0
    shutil.copy(capsys.readouterr().out.strip(), tmp_path / "VSJPlant.fmu")
    table = next(b for b in blocks() if b.startswith("time,tau_M"))
    (tmp_path / "plant_in.csv").write_text(table)
    assert main(["run", "VSJPlant.fmu", "--inputs", "plant_in.csv", "--no-plot"]) == 0
    assert "wrote results/VSJPlant/ (complete)" in capsys.readouterr().out
    names, ours = read(tmp_path / "results" / "VSJPlant" / "results.csv")
    rows = np.genfromtxt(table.splitlines()[1:], delimiter=",")
    inp = np.array([tuple(r) for r in rows], dtype=[("time", float), ("tau_M", float)])
    ref = simulate_fmu(str(tmp_path / "VSJPlant.fmu"), stop_time=2, output_interval=0.001, input=inp,
                       output=["phi_1", "phi_2"])
    for var in ("phi_1", "phi_2"):
        col = ours[:, names.index(f"VSJPlant.{var}")]
        # the master passes the constant step to doStep, fmpy t_(k+1) - t_k: the integrator's results differ in
        # the last bits (docs/other_fmus.md, "Step size"); 1e-9 of the signal's scale is far above that
        # and far below any difference in what was integrated
        assert np.max(np.abs(col - ref[var])) <= 1e-9 * np.max(np.abs(ref[var])), var
    printed = next(b for b in blocks() if b.startswith("0.499,"))
    for line in printed.split():
        t, *values = (float(x) for x in line.split(","))
        k = int(np.argmin(np.abs(ours[:, 0] - t)))
        assert [ours[k, names.index("VSJPlant.phi_1")], ours[k, names.index("VSJPlant.phi_2")]] == values, line
    scenario = next(b for b in blocks() if b.startswith("[experiment]"))
    (tmp_path / "plant_step.toml").write_text(scenario)
    assert main(["run", "plant_step.toml", "--no-plot", "-q"]) == 0
    driven_names, driven = read(tmp_path / "results" / "plant_step" / "results.csv")
    # one step earlier than with the table (Gauss-Seidel), as the doc says
    k = int(np.argmin(np.abs(driven[:, 0] - 0.5)))
    assert driven[k, driven_names.index("plant.phi_1")] == ours[k + 1, names.index("VSJPlant.phi_1")] != 0
