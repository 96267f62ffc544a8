"""The Python API (vsj_cosim.api, docs/api.md): a run from Python is `vsj-cosim run`'s run bit for bit, values
set in code are applied as --set applies them, a scenario built in code runs against its closed form, and the
observers see one start, rows in order and one end."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vsj_cosim
from vsj_cosim import api
from vsj_cosim.cli import main
from vsj_cosim.output.csv_writer import read_csv
from fmus_src.testfmus import probe  # noqa: F401 - a fixture

SHORT = {"experiment.stop_time": 0.3}  # 300 steps of paper_sine's 1 ms: every FMU, the controller loop closed


def cli_run(tmp_path: Path, *args: str) -> Path:
    out = tmp_path / "cli"
    assert main(["run", "paper_sine", "--stop-time", "0.3", "--no-plot", "-q", "--out", str(out), *args]) == 0
    return out


@pytest.mark.parametrize("engine", ["c", "python"])
def test_a_run_from_python_is_the_cli_run_bit_for_bit(tmp_path, engine):
    out = cli_run(tmp_path)
    csv = tmp_path / f"api-{engine}.csv"
    metrics = api.MetricsObserver(api.load("paper_sine").scenario.study.metrics)
    sim = api.load("paper_sine", SHORT)
    result = sim.run(engine=engine, observers=[api.CsvFile(csv), metrics], log=lambda _msg: None)
    # the CSV holds every double as its shortest round-trip decimal: reading it back is exact
    time, values, units = read_csv(out / "results.csv")
    assert list(values) == result.names == sim.recorded
    assert np.array_equal(time, result["time"])
    for name in result.names:
        assert np.array_equal(values[name], result[name].astype(np.float64), equal_nan=True), name
        assert units[name] == result.unit(name)
    assert csv.read_bytes() == (out / "results.csv").read_bytes()
    cli_metrics = json.loads((out / "metrics.json").read_text())["metrics"]
    assert [m.as_dict()["values"] for m in metrics.metrics] == [m["values"] for m in cli_metrics]
    assert [m.values for m in sim.metrics(result)] == [m.values for m in metrics.metrics]


def test_set_values_are_the_cli_overrides(tmp_path):
    out = cli_run(tmp_path, "--set", "plant.tau_L=1.5", "--set", "controller.pid.Kp=2.5")
    sim = api.load("paper_sine", SHORT).set("plant.tau_L", 1.5).set({"controller.pid.Kp": 2.5})
    result = sim.run(log=lambda _msg: None)
    time, values, _units = read_csv(out / "results.csv")
    assert np.array_equal(values["plant.tau_J"], result["plant.tau_J"])
    assert not np.array_equal(result["plant.tau_J"], api.load("paper_sine", SHORT).run(log=lambda _m: None)["plant.tau_J"])
    assert len(sim.set("experiment.stop_time", 0.1).run(log=lambda _m: None).time) == 101  # 0.1 s / 1 ms + 1


def test_bad_values_name_what_is_wrong():
    with pytest.raises(api.ScenarioError, match="unknown variable 'nope' of instance 'plant'"):
        api.load("paper_sine", {"plant.nope": 1.0})
    with pytest.raises(api.ScenarioError, match="no such scenario"):
        api.load("paper_sin")
    with pytest.raises(api.ScenarioError, match="not a TOML value"):
        api.load("paper_sine").set("plant.tau_L", object())
    sim = api.load("paper_sine", SHORT)
    with pytest.raises(api.ScenarioError, match="tau_L"):  # refused at set(), and nothing of it kept
        sim.set({"experiment.step": 2e-3, "plant.tau_L": "heavy"})
    assert sim.scenario.experiment.step == 1e-3 and len(sim.run(log=lambda _m: None).time) == 301
    with pytest.raises(KeyError, match="'plant.nope' is not recorded"):
        api.load("paper_sine", SHORT).run(log=lambda _m: None)["plant.nope"]


SINE = {"name": "sine_in_code", "experiment": {"start_time": 0.0, "stop_time": 0.5, "step": 1e-3},
        "instances": {"src": {"fmu": "VSJSignal", "parameters": {"mode": "sine", "offset": 2.0, "amplitude": 3.0,
                                                                  "frequency": 1.5, "phase": 0.25}}},
        "record": ["src.y"]}


def test_a_scenario_built_in_code_runs_against_its_closed_form():
    result = api.from_dict(SINE).run()
    t = result.time
    assert len(t) == 501 and np.array_equal(t, np.arange(501) * 1e-3)
    expected = 2.0 + 3.0 * np.sin(2 * math.pi * 1.5 * t + 0.25)
    # the FMU evaluates sin in C at its own time; libm and numpy may differ by an ulp or two of the argument
    # (<= 10, i.e. < 1e-14 rad) -> |dy| < 3 * 1e-14; 1e-12 leaves room and still catches any wrong parameter
    assert np.max(np.abs(result["src.y"] - expected)) < 1e-12
    assert SINE["name"] == "sine_in_code" and "plant" not in SINE["instances"]  # the caller's dict is untouched


def test_a_sweep_is_its_single_runs():
    sim = api.load("paper_sine", {"experiment.stop_time": 0.1})
    runs = sim.sweep({"plant.tau_L": [1.0, 2.5]}, jobs=1)
    assert [r.label for r in runs] == ["tau_L=1", "tau_L=2.5"] and not any(r.error for r in runs)
    for value, run in zip((1.0, 2.5), runs):
        single = api.load("paper_sine", {"experiment.stop_time": 0.1, "plant.tau_L": value}).run(log=lambda _m: None)
        assert all(np.array_equal(single[n], run.result[n]) for n in single.names)
        assert [m.values for m in run.metrics] == [m.values for m in sim.metrics(single)]
    with pytest.raises(api.ScenarioError, match="has no \\[sweep\\]"):
        sim.sweep()


class Recorder(api.Observer):
    def __init__(self):
        self.calls: list[tuple] = []

    def run_started(self, start):
        self.calls.append(("started", start))

    def rows_recorded(self, record, n_complete):
        self.calls.append(("rows", n_complete))

    def steps_done(self, fraction):
        self.calls.append(("steps", fraction))

    def run_ended(self, result):
        self.calls.append(("ended", result))


@pytest.mark.parametrize("engine", ["c", "python"])
def test_observers_see_one_start_rows_in_order_and_one_end(engine):
    sim = api.load("paper_sine", {"experiment.stop_time": 1.0})
    rec, series = Recorder(), api.TimeSeries()
    result = sim.run(engine=engine, observers=[rec, series])
    kinds = [c[0] for c in rec.calls]
    assert kinds[0] == "started" and kinds[-1] == "ended" and kinds.count("started") == kinds.count("ended") == 1
    start = rec.calls[0][1]
    assert (start.record, start.n_steps, start.engine) == (tuple(sim.recorded), 1000, engine)
    assert rec.calls[-1][1] is result and series.result is result
    assert np.array_equal(series.series("plant.K")[1], result["plant.K"])
    assert [c[1] for c in rec.calls if c[0] == "steps"][-1] == 1.0
    rows = [c[1] for c in rec.calls if c[0] == "rows"]
    assert rows == sorted(rows) and all(0 <= n <= 1001 for n in rows)
    if engine == "python":  # the Python loop's record is per type until the end: no rows while stepping
        assert rows == []


@pytest.mark.parametrize("engine", ["c", "python"])
def test_a_failed_run_tells_its_observers_with_the_partial_result(tmp_path, probe, engine):
    boom = {"name": "boom", "experiment": {"stop_time": 1.0, "step": 0.01}, "record": ["boom.ramp"],
            "instances": {"boom": {"fmu": str(probe), "parameters": {"fail_time": 0.05}}}}
    rec, csv = Recorder(), tmp_path / "partial.csv"
    with pytest.raises(api.SimulationError) as info:
        api.from_dict(boom).run(engine=engine, observers=[rec, api.CsvFile(csv)], log=lambda _m: None)
    ended = [c[1] for c in rec.calls if c[0] == "ended"]
    assert ended == [info.value.partial] and ended[0].status == "error"
    # Probe's doStep fails at t = 0.05: rows 0, 0.01 .. 0.05 recorded (tests/master/test_master.py)
    time, values, _units = read_csv(csv)
    assert np.array_equal(time, info.value.partial.time) and len(time) == 6


def test_to_pandas_says_what_to_install_without_pandas(monkeypatch):
    result = api.from_dict(SINE).run()
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if not installed
    with pytest.raises(ImportError, match="pip install pandas"):
        result.to_pandas()


def test_to_pandas_frame():
    pytest.importorskip("pandas")
    result = api.from_dict(SINE).run()
    frame = result.to_pandas()
    assert np.array_equal(frame.index.to_numpy(), result.time) and np.array_equal(frame["src.y"], result["src.y"])
    assert frame.attrs["units"]["time"] == "s"


def test_importing_the_package_loads_no_simulation_code():
    code = "import sys, vsj_cosim; print(sorted(m for m in ('numpy', 'fmpy', 'vsj_cosim.api') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert out.strip() == "[]"
    assert vsj_cosim.load is api.load and "load" in dir(vsj_cosim)
    assert sorted(vsj_cosim._API) == sorted(api.__all__)  # the package re-exports the API's names, all of them
