"""String variables connected and recorded (both backends): Probe a feeds its String input through to
y_str, which drives Probe b's u_str; results.csv quotes them (CSV rules), Binary is refused by name."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.master.run import run_scenario
from vsj_cosim.output.results import write_csv
from vsj_cosim.system.scenario import load_scenario

TEXT = 'hello, "world"'


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_strings_are_connected_and_recorded(tmp_path, probe, engine, algorithm):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.5, step=0.1, algorithm=algorithm),
                       instances={"a": (probe, {"u_str": TEXT}), "b": (probe, {})},
                       connections=[("a.y_str", "b.u_str")], record=["a.y_str", "b.y_str", "b.u_real"])
    res = run_scenario(load_scenario(f), engine=engine)
    a, b = res.values["a.y_str"], res.values["b.y_str"]
    assert a.dtype == object and list(a) == [TEXT] * 6
    # b fetched after a in Gauss-Seidel; after initialization both hold the text already (chains settle)
    assert list(b) == [TEXT] * 6
    write_csv(tmp_path / "r.csv", res)
    rows = list(csv.reader((tmp_path / "r.csv").open()))
    assert rows[0] == ["time [s]", "a.y_str [-]", "b.y_str [-]", "b.u_real [-]"]
    assert rows[1][1:3] == [TEXT, TEXT] and float(rows[-1][0]) == 0.5


def test_default_record_includes_string_outputs(tmp_path, probe):
    sc = load_scenario(write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.2, step=0.1),
                                      instances={"a": (probe, {"u_str": "x"})}))
    assert "a.y_str" in sc.experiment.record
    c, py = run_scenario(sc, engine="c"), run_scenario(sc, engine="python")
    for key in sc.experiment.record:
        np.testing.assert_array_equal(c.values[key], py.values[key])
    assert list(c.values["a.y_str"]) == ["x"] * 3
