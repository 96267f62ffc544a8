"""FMI 3.0's scalar types in the master (tests/fmus_src/Types3 feeds every one through), both backends: the
columns they map to (Float32 -> float64, Int8..UInt64 -> int32, Boolean -> bool), the values fmpy gives,
connections across kinds and FMI versions (Int64 -> Int32, Float32 -> an FMI 2.0 Real), and an integer
outside the int32 store stopping the run."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus_src.testfmus import build_test_fmu, probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.errors import SimulationError
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario

TYPES = ["f64", "f32", "i8", "u8", "i16", "u16", "i32", "u32", "i64", "u64", "bool"]
START = {"u_f64": 0.1, "u_f32": 0.1, "u_i8": -128, "u_u8": 255, "u_i16": -32768, "u_u16": 65535,
         "u_i32": -2147483648, "u_u32": 2147483647, "u_i64": -5, "u_u64": 7, "u_bool": True}
ENGINES = ["c", "python"]


@pytest.fixture(scope="module")
def types3(tmp_path_factory):
    return build_test_fmu("Types3", tmp_path_factory.mktemp("types3"))


@pytest.mark.parametrize("engine", ENGINES)
def test_every_fmi3_type_is_recorded_as_fmpy_gives_it(tmp_path, types3, engine):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.3, step=0.1),
                       instances={"t": (types3, START)})
    res = run_scenario(load_scenario(f), engine=engine)
    ref = simulate_fmu(str(types3), stop_time=0.3, output_interval=0.1, start_values=START)
    for name in TYPES:
        got, want = res.values[f"t.y_{name}"], ref[f"y_{name}"]
        assert got.dtype == {"f64": np.float64, "f32": np.float64, "bool": bool}.get(name, np.int32), name
        np.testing.assert_array_equal(got, want.astype(got.dtype), err_msg=name)
    assert res.values["t.y_f32"][0] == float(np.float32(0.1)) != 0.1


@pytest.mark.parametrize("engine", ENGINES)
def test_connections_across_kinds_and_fmi_versions(tmp_path, types3, probe, engine):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.3, step=0.1),
                       instances={"a": (types3, START), "b": (types3, {}), "p": (probe, {})},
                       connections=[("a.y_i64", "b.u_i32"), ("a.y_u16", "b.u_u8"), ("a.y_bool", "b.u_bool"),
                                    ("a.y_f32", "p.u_real"), ("a.y_i8", "p.u_int"), ("a.y_bool", "p.u_bool")],
                       record=["b.y_i32", "b.y_u8", "b.y_bool", "p.y_real", "p.y_int", "p.y_bool"])
    res = run_scenario(load_scenario(f), engine=engine)
    # Types3 computes y when it leaves initialization and in each step, so b's row 0 holds what a's outputs
    # were during initialization mode (not computed yet: 0)
    assert list(res.values["b.y_i32"]) == [0, -5, -5, -5]
    assert list(res.values["b.y_u8"]) == [0, 255, 255, 255]  # 65535 into a UInt8: the cast keeps the low byte
    assert list(res.values["p.y_real"]) == [float(np.float32(0.1))] * 4
    assert list(res.values["p.y_int"]) == [-128] * 4 and res.values["p.y_bool"].all() and res.values["b.y_bool"][1:].all()


@pytest.mark.parametrize("engine", ENGINES)
def test_an_integer_outside_the_int32_store_stops_the_run(tmp_path, types3, engine):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.3, step=0.1),
                       instances={"t": (types3, {"u_i64": 2 ** 40})}, record=["t.y_i64"])
    with pytest.raises(SimulationError) as info:
        run_scenario(load_scenario(f), engine=engine, log=lambda _m: None)
    assert info.value.function == "fmi3GetInt64" and info.value.instance == "t"


@pytest.mark.parametrize("engine", ENGINES)
def test_fmi3_terminate_simulation_ends_the_run_as_fmpy_does(tmp_path, types3, engine):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.1),
                       instances={"t": (types3, {"terminate_time": 0.45, "u_i32": 3})}, record=["t.y_i32"])
    res = run_scenario(load_scenario(f), engine=engine, log=lambda _m: None)
    ref = simulate_fmu(str(types3), stop_time=1.0, output_interval=0.1,
                       start_values={"terminate_time": 0.45, "u_i32": 3}, output=["y_i32"])
    assert res.status == "terminated" and res.status_instance == "t" and res.status_time == 0.5
    np.testing.assert_array_equal(res.time, ref["time"])  # fmpy: the row after the terminating step is the last
    np.testing.assert_array_equal(res.values["t.y_i32"], ref["y_i32"])


@pytest.mark.parametrize("column, value, message", [
    ("u_i64", "-9223372036854775808", "outside [-2147483648, 2147483647] (the master carries integers as 32-bit"),
    ("u_u64", "18446744073709551615", "outside [0, 2147483647]"),
    ("u_u32", "4294967296", "outside [0, 2147483647]"),
    ("u_u32", "-1", "outside [0, 2147483647]"),
])
def test_integer_table_values_beyond_the_int_store_are_refused_at_load(tmp_path, types3, column, value, message):
    """Issue 25's probe: Int64/UInt64 limits in an input table crashed the master with OverflowError in
    layout.set_table_row (traceback, no folder). The values are checked against the variable's type and the
    master's 32-bit integer store when the table is read, naming the file, row and column."""
    from vsj_cosim.errors import ScenarioError

    (tmp_path / "in.csv").write_text(f"time,{column}\n0,{value}\n")
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.3, step=0.1), instances={"t": (types3, {})})
    f.write_text(f.read_text() + 'inputs = "in.csv"\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    text = str(info.value)
    assert "in.csv" in text and f"row 2, column 2 ('{column}')" in text and message in text, text


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("value", [2 ** 31, 2 ** 32 - 1])
def test_a_uint32_beyond_the_int_store_is_reported_as_the_masters_limit(tmp_path, types3, engine, value):
    """Issue 25: a valid UInt32 above 2^31 - 1 fetched from an FMU was reported as `fmi3GetUInt32 returned fmi2Error
    ... (the FMU logged no message)`, blaming the FMU in FMI 2.0's words. Now the master names its own limit, the
    variable and the value (Types3's y_u32 is its input u_u32, whose start value is set here)."""
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.3, step=0.1),
                       instances={"t": (types3, {"u_u32": value})}, record=["t.y_u32"])
    with pytest.raises(SimulationError) as info:
        run_scenario(load_scenario(f), engine=engine, log=lambda _m: None)
    text = str(info.value)
    assert text.startswith(f"instance 't': y_u32 = {value} (UInt32, from fmi3GetUInt32 at t = 0 s) is a valid FMI 3.0 "
                           "value, but beyond the master's limit: it carries integers as 32-bit C ints "
                           "[-2147483648, 2147483647]"), text
    assert info.value.instance == "t" and info.value.function == "fmi3GetUInt32"


ARRAYS = """    <Float64 name="A" valueReference="300" causality="parameter" variability="fixed" start="1 0 0 0 1 0 0 0 1">
      <Dimension start="3"/><Dimension start="3"/></Float64>
"""


def with_array(types3, folder) -> str:  # noqa: ANN001
    """Types3 with a 3 x 3 Float64 parameter A (an FMI 3.0 array) declared in its modelDescription.xml."""
    import zipfile  # noqa: PLC0415

    out = folder / "Arrays3.fmu"
    with zipfile.ZipFile(types3) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"  </ModelVariables>", ARRAYS.encode() + b"  </ModelVariables>")
            dst.writestr(item, data)
    return out


def test_an_fmi3_array_is_refused_at_load_naming_it(tmp_path, types3):
    """Issue 25: an FMU with an FMI 3.0 array was refused with `could not convert string to float: '1 0 0 0 1 0 0 0
    1'` (its start read as one number). Now the load names the variable and its dimensions."""
    from vsj_cosim.errors import ScenarioError  # noqa: PLC0415

    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.3, step=0.1),
                       instances={"t": (with_array(types3, tmp_path), {})})
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    assert "instances.t.fmu" in str(info.value)
    assert "arrays are not supported (variable A, dimensions 3 x 3)" in str(info.value)
    assert "could not convert" not in str(info.value)
