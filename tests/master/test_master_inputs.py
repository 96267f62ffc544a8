"""Input tables (`inputs = "file.csv"`): the Probe test FMU (every FMI 2.0 type fed through) driven by a table
gives exactly the values fmpy.simulate_fmu gives with the same table (linear Reals with a discontinuity,
held Integers and Booleans, before the first and after the last row), in both backends; bad tables are
scenario errors naming file, row and column."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.errors import ScenarioError
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario

# Rows start after start_time (hold the first values before), a repeated time (a step in u_real at 0.45),
# irregular spacing and a last row before stop_time (hold the last values after).
TABLE = """time,u_real [-],u_int,u_bool
0.05,1.0,3,false
0.2,2.5,-7,true
0.45,0.1,-7,1
0.45,-4.0,12,0
0.73,1e-3,5,true
1.21,3.3,5,false
"""
OUTPUTS = ["y_real", "y_int", "y_bool", "ramp"]


def fmpy_input(text: str) -> np.ndarray:
    rows = [r.split(",") for r in text.strip().splitlines()[1:]]
    dtype = [("time", np.float64), ("u_real", np.float64), ("u_int", np.int32), ("u_bool", np.bool_)]
    return np.array([(float(a), float(b), int(c), d.strip() in ("true", "1")) for a, b, c, d in rows], dtype=dtype)


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_table_driven_feedthrough_equals_fmpy_bit_for_bit(tmp_path, probe, engine, algorithm):
    (tmp_path / "in.csv").write_text(TABLE)
    f = write_scenario(tmp_path / "s.toml", record=[f"p.{v}" for v in OUTPUTS],
                       experiment=dict(stop_time=1.5, step=0.01, algorithm=algorithm),
                       instances={"p": (probe, {})})
    f.write_text(f.read_text() + 'inputs = "in.csv"\n')
    res = run_scenario(load_scenario(f), engine=engine)
    ref = simulate_fmu(str(probe), stop_time=1.5, output_interval=0.01, input=fmpy_input(TABLE), output=OUTPUTS)
    np.testing.assert_array_equal(res.time, ref["time"])
    for v in OUTPUTS[:3]:  # every type fed through: the very values fmpy set
        np.testing.assert_array_equal(res.values[f"p.{v}"], ref[v], err_msg=v)
        assert res.values[f"p.{v}"].dtype == {"y_real": np.float64, "y_int": np.int32, "y_bool": bool}[v]
    # ramp = t + h inside the FMU: fmpy passes h_k = t_(k+1) - t_k, the master the constant step (as every
    # shipped result is computed), which differ in the last bit at some k
    np.testing.assert_allclose(res.values["p.ramp"], ref["ramp"], rtol=4e-16, atol=0)
    y = res.values["p.y_real"]
    assert y[0] == 1.0 and y[-1] == 3.3 and 0.1 < y[30] < 2.5  # held, held, interpolated


@pytest.mark.parametrize("table, where, message", [
    ("time,u_nope\n0,1\n", "row 1, column 2 ('u_nope')", "no such variable"),
    ("time,y_real\n0,1\n", "row 1, column 2 ('y_real')", "is output, not an input"),
    ("time,u_real\n0,1\n0.5,2\n0.2,3\n", "row 4, column 1 ('time')", "must not decrease"),
    ("time,u_int\n0,1\n0.5,2.5\n", "row 3, column 2 ('u_int')", "expected an integer"),
    ("time,u_bool\n0,maybe\n", "row 2, column 2 ('u_bool')", "true, false, 1 or 0"),
    ("time,u_real [m]\n0,1\n", "row 1, column 2 ('u_real')", "unit mismatch"),
    ("t,u_real\n0,1\n", "row 1, column 1", "must be 'time'"),
    ("time,u_real\n0\n", "row 2", "expected 2 values"),
    # issue 25's probes: 2^31 in a later row was fed as -2^31; in the first row, or inf, a traceback; hours as s
    ("time,u_int\n0,1\n0.5,2147483648\n", "row 3, column 2 ('u_int')", "outside [-2147483648, 2147483647]"),
    ("time,u_int\n0,-2147483649\n", "row 2, column 2 ('u_int')", "outside [-2147483648, 2147483647]"),
    ("time,u_int\n0,inf\n", "row 2, column 2 ('u_int')", "expected an integer"),
    ("time,u_int\n0,9223372036854775808\n", "row 2, column 2 ('u_int')", "outside"),
    ("time [h],u_real\n0,1\n", "row 1, column 1", "time must be in seconds"),
])
def test_bad_tables_name_file_row_and_column(tmp_path, probe, table, where, message):
    (tmp_path / "in.csv").write_text(table)
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.1), instances={"p": (probe, {})})
    f.write_text(f.read_text() + 'inputs = "in.csv"\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    text = str(info.value)
    assert "in.csv" in text and where in text and message in text, text


def test_a_column_for_a_connected_input_is_refused(tmp_path, probe):
    (tmp_path / "in.csv").write_text("time,u_real\n0,1\n")
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.1),
                       instances={"p": (probe, {}), "q": (probe, {})}, connections=[("q.ramp", "p.u_real")])
    text = f.read_text().replace('[instances.q]', 'inputs = "in.csv"\n[instances.q]')
    f.write_text(text)
    with pytest.raises(ScenarioError, match=r"p\.u_real' is already driven by a connection"):
        load_scenario(f)


def test_an_input_table_beyond_the_size_limit_is_refused_before_reading(tmp_path, probe, monkeypatch):
    from vsj_cosim.system import inputs

    (tmp_path / "in.csv").write_text("time,u_real\n" + "0,1\n" * 1000)
    monkeypatch.setattr(inputs, "MAX_TABLE_BYTES", 1000)
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.1), instances={"p": (probe, {})})
    f.write_text(f.read_text() + 'inputs = "in.csv"\n')
    with pytest.raises(ScenarioError, match="more than the limit"):
        load_scenario(f)
