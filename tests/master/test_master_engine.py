"""run_scenario's two stepping loops: engine="c" (vsj_cosim.master.fastloop) and engine="python" give the same
record bit for bit, the same failures and partial records, report progress, and fall back cleanly."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.master import step_compiled as loop_compiled
from vsj_cosim.errors import SimulationError
from vsj_cosim.master.run import rows_written, run_scenario
from vsj_cosim.system.scenario import load_scenario

SINE = ROOT / "scenarios" / "paper_sine.toml"
# Integer and Boolean outputs of the plant, besides the scenario's own Real and Boolean columns
EXTRA_RECORD = ["plant.psi_stop", "plant.theta_R_stop", "plant.crank_stuck"]


def sine(*overrides: str):
    sc = load_scenario(SINE, ["experiment.stop_time=0.4", *overrides])
    return sc.with_experiment(record=list(sc.experiment.record) +
                              [r for r in EXTRA_RECORD if r not in sc.experiment.record])


def assert_identical(a, b) -> None:
    assert np.array_equal(a.time, b.time)
    assert a.values.keys() == b.values.keys()
    for key in a.values:
        assert a.values[key].dtype == b.values[key].dtype, key
        assert np.array_equal(a.values[key], b.values[key]), key


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_engines_record_the_same_values_bit_for_bit(algorithm):
    sc = sine(f'experiment.algorithm="{algorithm}"')
    c = run_scenario(sc, log=lambda _m: None, engine="c")
    py = run_scenario(sc, log=lambda _m: None, engine="python")
    assert (c.engine, py.engine) == ("c", "python")
    assert c.complete and py.complete and len(c.time) == sc.experiment.n_steps + 1
    assert_identical(c, py)
    kinds = {str(v.dtype) for v in c.values.values()}
    assert {"float64", "int32", "bool"} <= kinds, kinds  # every FMI base type took part
    # The run is not trivially constant: the comparison above could tell a wrong loop from a right one.
    assert np.ptp(c.values["plant.K"]) > 100.0


def test_jacobi_differs_from_gauss_seidel():
    """Otherwise the algorithm tests above would not show that the compiled loop honours it."""
    gs = run_scenario(sine(), log=lambda _m: None, engine="c")
    ja = run_scenario(sine('experiment.algorithm="jacobi"'), log=lambda _m: None, engine="c")
    assert not np.array_equal(gs.values["controller.tau_R"], ja.values["controller.tau_R"])


def test_failing_fmu_gives_the_same_error_and_partial_record(tmp_path, probe, lag_fmu):
    f = write_scenario(tmp_path / "fail.toml", record=["boom.ramp", "lag.y", "lag.u"],
                       experiment=dict(stop_time=1.0, step=0.01),
                       instances={"boom": (probe, {"fail_time": 0.05}), "lag": (lag_fmu, {"tau": 0.1})},
                       connections=[("boom.ramp", "lag.u")])
    sc = load_scenario(f)
    errors = {}
    for engine in ("c", "python"):
        with pytest.raises(SimulationError) as info:
            run_scenario(sc, log=lambda _m: None, engine=engine)
        errors[engine] = info.value
    c, py = errors["c"], errors["python"]
    assert str(c) == str(py)
    assert "deliberate failure" in str(c) and "instance 'boom'" in str(c)
    assert (c.instance, c.function, c.status, c.time) == (py.instance, py.function, py.status, py.time)
    assert c.partial is not None and not c.partial.complete and c.partial.engine == "c"
    assert len(c.partial.time) == 6  # rows at 0 .. 0.05 s
    assert_identical(c.partial, py.partial)
    np.testing.assert_allclose(c.partial.values["boom.ramp"], c.partial.time, atol=1e-12)


def test_progress_is_reported_during_and_at_the_end_of_a_compiled_run(monkeypatch):
    monkeypatch.setattr(loop_compiled, "PROGRESS_INTERVAL", 0.001)
    sc = load_scenario(SINE, ["experiment.stop_time=1.0", "experiment.step=1e-4"])  # 10000 steps
    calls: list[float] = []
    with_progress = run_scenario(sc, log=lambda _m: None, engine="c", progress=calls.append)
    assert calls and calls[-1] == 1.0
    assert calls == sorted(calls) and all(0.0 <= x <= 1.0 for x in calls)
    assert any(0.0 < x < 1.0 for x in calls), calls  # reported while the loop ran, not only at the end
    # The progress path records into a NaN-prefilled array: same values as without progress.
    assert_identical(with_progress, run_scenario(sc, log=lambda _m: None, engine="c"))


def test_progress_with_the_python_engine():
    calls: list[float] = []
    run_scenario(sine(), log=lambda _m: None, engine="python", progress=calls.append)
    assert len(calls) > 10 and calls[-1] == 1.0 and calls == sorted(calls)


def test_rows_written_counts_the_leading_written_rows():
    values = np.full((7, 2), np.nan)
    assert rows_written(values) == 0
    values[:3] = 1.0
    assert rows_written(values) == 3
    values[3, 1] = 0.0  # a row counts as soon as one of its values is in
    assert rows_written(values) == 4
    values[:] = 2.0
    assert rows_written(values) == 7
    assert rows_written(np.full((5, 0), np.nan)) == 0


def test_falls_back_to_python_with_one_notice(monkeypatch):
    import vsj_cosim.master.fastloop as fastloop

    def no_compiler():
        raise fastloop.FastLoopBuildError("no C compiler found (tried $CC, cc, gcc, clang)\nsecond line")

    monkeypatch.setattr(fastloop, "load_library", no_compiler)
    monkeypatch.setattr(loop_compiled, "_COMPILED", [])
    messages: list[str] = []
    sc = sine("experiment.stop_time=0.05")
    first = run_scenario(sc, log=messages.append, engine="c")
    second = run_scenario(sc, log=messages.append, engine="c")
    assert first.engine == second.engine == "python"
    notices = [m for m in messages if "compiled stepping loop is not available" in m]
    assert len(notices) == 1 and "no C compiler" in notices[0] and "\n" not in notices[0]


def test_unknown_engine_is_refused():
    with pytest.raises(ValueError, match="engine 'fortran'"):
        run_scenario(sine(), engine="fortran")


# ---------------------------------------------------------------- setup caches (vsj_cosim.fmi.fmus)

def test_extraction_cache_is_keyed_by_content(tmp_path, monkeypatch, plant_fmu, signal_fmu):
    import shutil

    from vsj_cosim.fmi import fmus

    monkeypatch.setenv(fmus.UNZIP_CACHE_ENV, str(tmp_path / "cache"))
    plant, signal = plant_fmu, signal_fmu
    a = fmus.unzipped(plant)
    assert a.parent == tmp_path / "cache" and a.name == fmus.content_hash(plant)
    assert (a / "modelDescription.xml").is_file() and fmus.unzipped(plant) == a
    same = tmp_path / "copy" / "Plant.fmu"  # same bytes elsewhere: same folder
    same.parent.mkdir()
    shutil.copyfile(plant, same)
    assert fmus.unzipped(same) == a
    changed = tmp_path / "changed.fmu"  # one path, new content: a new folder and a re-read description
    shutil.copyfile(plant, changed)
    assert fmus.model_description(changed).coSimulation.modelIdentifier == "VSJPlant"
    shutil.copyfile(signal, changed)
    b = fmus.unzipped(changed)
    assert b != a and "VSJSignal" in (b / "modelDescription.xml").read_text()
    assert fmus.model_description(changed).coSimulation.modelIdentifier == "VSJSignal"
    assert not [p for p in (tmp_path / "cache").iterdir() if p.name.startswith(".")]  # no temporary folders left


def test_concurrent_processes_extract_one_fmu_into_one_folder(tmp_path, plant_fmu):
    import os
    import subprocess
    import sys

    plant = plant_fmu
    code = "import sys; from vsj_cosim.fmi.fmus import unzipped; print(unzipped(sys.argv[1]))"
    env = {**os.environ, "VSJ_UNZIP_CACHE": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", code, str(plant)], stdout=subprocess.PIPE, text=True, env=env)
             for _ in range(4)]
    outs = {p.communicate()[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    assert len(outs) == 1 and Path(outs.pop(), "modelDescription.xml").is_file()
    from vsj_cosim.fmi.fmus import content_hash

    assert [p.name for p in (tmp_path / "cache").iterdir()] == [content_hash(plant)]  # no temporary folders left


def test_runs_from_the_cache_match_a_fresh_extraction(tmp_path, monkeypatch):
    """A run from a just-filled, empty cache and one from the filled cache record the same values."""
    from vsj_cosim.fmi import fmus

    monkeypatch.setenv(fmus.UNZIP_CACHE_ENV, str(tmp_path / "cache"))
    sc = sine("experiment.stop_time=0.1")
    first = run_scenario(sc, log=lambda _m: None)
    assert len(list((tmp_path / "cache").iterdir())) == 3  # VSJSignal (twice in the scenario), controller, plant
    assert_identical(first, run_scenario(sc, log=lambda _m: None))


def test_cli_header_names_the_fallback_engine(tmp_path, monkeypatch, capsys):
    import vsj_cosim.master.fastloop as fastloop
    from vsj_cosim.cli import main

    def no_compiler():
        raise fastloop.FastLoopBuildError("no C compiler found (tried $CC, cc, gcc, clang)")

    monkeypatch.setattr(fastloop, "load_library", no_compiler)
    monkeypatch.setattr(loop_compiled, "_COMPILED", [])
    assert main(["run", "paper_sine", "--stop-time", "0.02", "--no-plot", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "compiled stepping loop is not available (no C compiler" in out
    assert "  engine: python (" in out and "(python loop)" in out
