"""End to end through the CLI: the paper's scenarios meet their bounds, and every output is written properly."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import plant_oracle as o

from conftest import ROOT
from scenario_files import scenario_text
from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from vsj_cosim.output.atomic import atomic_open
from vsj_cosim.cli import main
from vsj_cosim.output.results import read_csv

SCEN = ROOT / "scenarios"


def metrics_of(out: Path) -> dict:
    data = json.loads((out / "metrics.json").read_text())
    return {m["name"]: m["values"] for m in data["metrics"]}


@pytest.fixture(scope="module")
def sine_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sine")
    assert main(["run", str(SCEN / "paper_sine.toml"), "--out", str(out)]) == 0
    return out


def test_sine_meets_the_tracking_bound(sine_run):
    m = metrics_of(sine_run)["stiffness tracking |K - K_e|/K_e"]
    assert m["mean"] < 0.01, m
    assert m["rms"] >= m["mean"] and m["max"] >= m["rms"]


def test_sine_outputs(sine_run, capsys):
    t, values, units = read_csv(sine_run / "results.csv")
    assert len(t) == 2001 and t[0] == 0.0 and abs(t[-1] - 2.0) < 1e-9
    assert units["plant.K"] == "N.m/rad" and units["plant.psi"] == "rad" and units["controller.tau_R"] == "N.m"
    assert units["kref.y"] == "N.m/rad"  # VSJSignal.y declares none: it takes the unit of the input it drives
    np.testing.assert_allclose(values["kref.y"], 1000 * np.sin(2 * np.pi * t) + 2000, rtol=1e-9)
    header = (sine_run / "results.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],kref.y [")
    data = json.loads((sine_run / "metrics.json").read_text())
    assert data["algorithm"] == "gauss-seidel" and data["status"] == "complete"
    assert data["order"] == ["kref", "dist", "controller", "plant"]
    assert any("Eq. 32" in n for n in data["notes"]) and any("354" in n for n in data["notes"])
    pngs = sorted(p.name for p in sine_run.glob("*.png"))
    assert {"fig19a", "fig20a", "fig21a", "fig22a"} <= {p.split("_")[0] for p in pngs}
    assert all((sine_run / p).stat().st_size > 10_000 for p in pngs)
    assert not list(sine_run.glob("*.part")) and not list(sine_run.glob(".*"))
    # the resolved copy is itself a valid scenario that reproduces the run exactly
    out2 = sine_run.parent / "sine_again"
    assert main(["run", str(sine_run / "scenario.resolved.toml"), "--out", str(out2), "--no-plot"]) == 0
    _t2, values2, _u = read_csv(out2 / "results.csv")
    np.testing.assert_array_equal(values2["plant.K"], values["plant.K"])
    # a later run into the same folder without plots removes the earlier plots (they would look current)
    import shutil
    reused = sine_run.parent / "sine_reused"
    shutil.copytree(sine_run, reused)
    assert main(["run", str(SCEN / "paper_sine.toml"), "--out", str(reused), "--no-plot", "--stop-time", "0.1"]) == 0
    assert not list(reused.glob("*.png"))
    assert len(read_csv(reused / "results.csv")[0]) == 101
    capsys.readouterr()


def test_random_meets_the_tracking_bound(tmp_path):
    assert main(["run", str(SCEN / "paper_random.toml"), "--out", str(tmp_path), "--no-plot"]) == 0
    m = metrics_of(tmp_path)["stiffness tracking |K - K_e|/K_e"]
    assert m["mean"] < 0.02, m
    _t, values, _u = read_csv(tmp_path / "results.csv")
    k_ref = values["kref.y"]
    assert abs(np.mean(k_ref) - 2000) < 100 and 30 < np.std(k_ref) < 300  # variance 10000 -> std 100
    # the crank starts at the angle of K_ref(0), so there is no start-up stiffness transient
    assert values["plant.K"][0] == pytest.approx(k_ref[0], rel=1e-6)


@pytest.mark.parametrize("height", [None, "-0.17453292519943295"], ids=["shipped +10 deg", "-10 deg"])
def test_step_meets_the_papers_tuned_response(tmp_path, capsys, height):
    # the ideal-fast gains on paper_step.toml's idealised joint (ideal drive and sensors, no delay, no slew limit,
    # all set by the file); the file itself runs the `paper` set, which reproduces Fig. 18 instead of beating
    # it: tests/test_closed_loop.py::test_paper_step_reproduces_fig_18
    extra = ["--set", "controller.pid.Kp=1.9", "--set", "controller.pid.Ki=36.0", "--set", "controller.pid.Kd=0.018",
             "--set", "controller.pid.Tf=3.5e-4"]
    extra += ["--set", f"cmd.stepHeight={height}"] if height else []
    assert main(["run", str(SCEN / "paper_step.toml"), "--out", str(tmp_path), "--no-plot", *extra]) == 0
    out = capsys.readouterr().out
    m = metrics_of(tmp_path)["crank angle step"]
    assert 0 < m["overshoot"] <= 0.103, m
    assert 0 < m["rise_time"] <= 0.0299, m
    assert 0 < m["settling_time"] <= 0.329, m
    assert "10.3 %" in out and "29.9 ms" in out and "329 ms" in out  # the paper's values beside ours


def test_open_loop_settles_at_1_586_rad_s(tmp_path, capsys):
    assert main(["run", str(SCEN / "paper_open_loop.toml"), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    ks = []
    for combo in summary["combinations"]:
        by = {m["name"]: m["values"] for m in combo["metrics"]}
        assert abs(by["final output speed"]["value"] - 1.586) < 0.002, combo
        ks.append(by["stiffness at t = 0"]["value"])
        assert (tmp_path / combo["folder"] / "results.csv").is_file()
    # the scenario's K values, the last the crank's lower stop: Eq. 22 at l(120 deg) in closed form; the plant
    # starts at the crank angle the controller's cubic inverse gives, so 1e-4 is the inversion's tolerance
    k_max = o.stiffness(o.length(o.P.theta_min))
    np.testing.assert_allclose(ks, [368, 1000, 2000, k_max], rtol=1e-4)
    assert {"fig14", "fig15", "fig16"} <= {p.name.split("_")[0] for p in tmp_path.glob("*.png")}
    assert "K = 368 N.m/rad" in out and "paper" in out
    # what the scenario notes and docs/scenarios.md ("Figures") state about Figs. 14-16, measured here
    from scipy.signal import find_peaks
    peaks, rates = [], []
    for combo in summary["combinations"]:
        t, v, _u = read_csv(tmp_path / combo["folder"] / "results.csv")
        tau = v["plant.tau_J"]
        peaks.append(tau.max())
        ring = np.abs(tau - tau[t > 1.5].mean())
        k, _ = find_peaks(ring)
        k = k[(t[k] > 0.05) & (t[k] < 1.5)]
        rates.append(-np.polyfit(t[k], np.log(ring[k]), 1)[0])  # envelope exp(-rate t)
        deviation = v["plant.phi_2"] - 1.586 * t  # Fig. 14 as plotted: minus the steady ramp
        combo["offset"] = deviation[-1]
    assert np.all(np.diff(peaks) > 0.1), peaks  # Fig. 16: the peak grows with K (opposite of the caption)
    assert np.ptp(rates) < 0.15 and all(2.25 < r < 2.6 for r in rates), rates  # the same ~2.4 /s for every K
    offsets = [c["offset"] for c in summary["combinations"]]
    assert np.all(np.diff(offsets) > 0) and np.ptp(offsets) > 0.004, offsets  # the curves separate


def test_default_output_folder_and_overrides(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(SCEN / "paper_open_loop.toml"), "--stop-time", "0.05", "--step", "0.0005",
                 "--set", "plant.tau_L=1.0", "--no-plot", "--jobs", "1"])
    assert code == 0
    # a run with overrides goes to its own folder, named by the overrides, and says so: the baseline's
    # results/paper_open_loop/ is not touched
    (out,) = (tmp_path / "results").iterdir()
    assert out.name.startswith("paper_open_loop-") and len(out.name) == len("paper_open_loop-") + 8
    resolved = (out / "scenario.resolved.toml").read_text()
    assert "stop_time = 0.05" in resolved and "step = 0.0005" in resolved and "tau_L = 1.0" in resolved
    t, _v, _u = read_csv(next(out.glob("K_368*")) / "results.csv")
    assert len(t) == 101
    text = capsys.readouterr().out
    assert "order plant" in text and f"output: results/{out.name}/" in text
    # the header gives the effective values beside the file's
    assert "experiment.stop_time = 0.05 (file: 2.0)" in text and "plant.tau_L = 1.0 (file: 2.0)" in text
    assert json.loads((out / "summary.json").read_text())["overrides"]
    # the same overrides in another order and spelling name the same folder; others another one
    from vsj_cosim.cli.overrides import folder_suffix
    assert folder_suffix(["experiment.stop_time=0.05", "plant.tau_L=1.0"]) == \
        folder_suffix(["plant.tau_L=1", "experiment.stop_time=0.05"])
    assert folder_suffix(["plant.tau_L=1.0"]) != folder_suffix(["plant.tau_L=1.5"])


def test_list_and_help(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("paper_sine", "paper_random", "paper_step", "paper_open_loop"):
        assert name in out
    assert "Figs. 19a-22a" in out
    for cmd in ("run", "validate", "list", "build", "design"):
        with pytest.raises(SystemExit) as info:
            main([cmd, "--help"])
        assert info.value.code == 0
        assert "usage: vsj-cosim" in capsys.readouterr().out


def test_console_script_runs_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[experiment]\nstop_time = 1\nstep = 0\n[instances.p]\nfmu = \"VSJPlant\"\n")
    proc = subprocess.run([sys.executable, "-m", "vsj_cosim.cli", "validate", str(bad)], capture_output=True,
                          text=True, cwd=tmp_path)
    assert proc.returncode == 2 and "experiment.step" in proc.stderr and "Traceback" not in proc.stderr


def test_run_accepts_an_ssp_file(tmp_path, capsys):
    """run delegates .ssp files to vsj_cosim.interop.ssp.load_ssp; without that module it says so (exit 2)."""
    if importlib.util.find_spec("vsj_cosim.interop.ssp") is None:
        f = tmp_path / "x.ssp"
        f.write_bytes(b"PK")
        assert main(["run", str(f)]) == 2
        assert "vsj_cosim.interop.ssp" in capsys.readouterr().err
        return
    toml = tmp_path / "ol.toml"
    toml.write_text(scenario_text({"stop_time": 0.1, "step": 0.001},
                                  {"plant": ("VSJPlant", {"tau_M": 0.64, "tau_L": 2.0, "theta_R_start": 3.0})}, name="ol"))
    ssp = tmp_path / "ol.ssp"
    assert main(["export-ssp", str(toml), "-o", str(ssp)]) == 0
    assert main(["run", str(ssp), "--out", str(tmp_path / "a"), "--no-plot", "--set", "plant.tau_L=1.5"]) == 0
    assert main(["run", str(toml), "--out", str(tmp_path / "b"), "--no-plot", "--set", "plant.tau_L=1.5"]) == 0
    _t, va, _u = read_csv(tmp_path / "a" / "results.csv")
    _t, vb, _u = read_csv(tmp_path / "b" / "results.csv")
    for name in ("plant.w_2", "plant.K", "plant.tau_J"):
        np.testing.assert_allclose(va[name], vb[name], rtol=1e-12, atol=1e-12)
    assert len(va["plant.w_2"]) == 101
    capsys.readouterr()


def test_failed_run_keeps_the_recorded_rows(tmp_path, capsys, probe):
    # Probe returns fmi2Error at fail_time (pythonfmu's Failer returns fmi2Discard + fmi2Terminated: a normal end)
    f = tmp_path / "fail.toml"
    f.write_text(f'record = ["boom.ramp"]\n[experiment]\nstop_time = 1.0\nstep = 0.01\n'
                 f'[instances.boom]\nfmu = "{probe}"\n'
                 'parameters = { fail_time = 0.1 }\n[[plots]]\ntitle = "y"\nseries = ["boom.ramp"]\n')
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "instance 'boom'" in err and "t = 0.1 s" in err and "deliberate failure" in err
    assert "Traceback" not in err
    t, values, _u = read_csv(out / "results.csv")
    assert len(t) == 11 and abs(t[-1] - 0.1) < 1e-9
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "failed" and "deliberate failure" in data["error"]
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_atomic_write_never_leaves_a_partial_file(tmp_path):
    target = tmp_path / "results.csv"
    target.write_text("old complete content\n")
    with pytest.raises(RuntimeError):
        with atomic_open(target) as fh:
            fh.write("half of the new")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old complete content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["results.csv"]
    with atomic_open(target) as fh:
        fh.write("new\n")
    assert target.read_text() == "new\n"


def test_design_command(tmp_path, capsys):
    assert main(["design", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    # the paper's own figures: the stiffness range [368, 3968] N.m/rad (Sec. 3, Table 2) and gamma_min = 42.81 deg
    # (Eq. 3); the corrected Eq. 20 form of MODEL_NOTES.md
    assert "3968" in out and "368" in out and "l^3 + 3 L l^2" in out and "42.81" in out
    assert {"fig08", "fig09", "fig10", "fig12"} <= {p.name.split("_")[0] for p in tmp_path.glob("*.png")}
    data = json.loads((tmp_path / "design.json").read_text())
    # MODEL_NOTES.md's check values (Eq. 22, corrected form, over theta_R 120 .. 190 deg): K from 3901.1 to 354.1,
    # given to 0.1 N.m/rad there, hence the bound
    assert abs(data["range"]["K_max"] - 3901.1) < 0.1 and abs(data["range"]["K_min"] - 354.1) < 0.1


def test_engines_from_the_cli_write_identical_results(tmp_path, capsys):
    outs = {}
    for engine in ("c", "python"):
        outs[engine] = tmp_path / engine
        assert main(["run", "paper_sine", "--stop-time", "0.2", "--no-plot", "--engine", engine,
                     "--out", str(outs[engine])]) == 0
        text = capsys.readouterr().out
        assert f"  engine: {engine} (" in text and f"({engine} loop)" in text
    assert (outs["c"] / "results.csv").read_bytes() == (outs["python"] / "results.csv").read_bytes()
    with pytest.raises(SystemExit) as info:
        main(["run", "paper_sine", "--engine", "fortran"])
    assert info.value.code == 2
    capsys.readouterr()


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_sweep_on_a_dask_cluster_from_the_cli_equals_the_local_pool(tmp_path, capsys):
    import distributed  # the [test] extra installs it (through [dask])

    common = ["run", "paper_open_loop", "--stop-time", "0.1", "--no-plot"]
    assert main(common + ["--out", str(tmp_path / "local"), "--jobs", "2"]) == 0
    assert "sweep runs on: local worker processes (2)" in capsys.readouterr().out
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        address = cluster.scheduler_address
        assert main(common + ["--out", str(tmp_path / "dask"), "--scheduler", address]) == 0
        assert f"sweep runs on: Dask scheduler {address}" in capsys.readouterr().out
        assert main(common + ["--out", str(tmp_path / "shipped"), "--scheduler", address, "--ship-fmus"]) == 0
        capsys.readouterr()
    local = sorted(p.relative_to(tmp_path / "local") for p in (tmp_path / "local").glob("*/results.csv"))
    assert len(local) == 4  # one per combination of the [sweep]
    for remote in ("dask", "shipped"):
        assert sorted(p.relative_to(tmp_path / remote) for p in (tmp_path / remote).glob("*/results.csv")) == local
        for rel in local:
            assert (tmp_path / remote / rel).read_bytes() == (tmp_path / "local" / rel).read_bytes(), (remote, rel)
    # The combinations differ, so equal files are not four copies of one run.
    assert len({(tmp_path / "local" / rel).read_bytes() for rel in local}) == 4


def test_unreachable_scheduler_and_misused_options_exit_2(tmp_path, capsys, monkeypatch):
    import socket

    from vsj_cosim.study import sweep_dask

    monkeypatch.setattr(sweep_dask, "CONNECT_TIMEOUT_S", 1.0)

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(["run", "paper_open_loop", "--stop-time", "0.01", "--no-plot", "--out", str(tmp_path / "x"),
                 "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert code == 2 and "--scheduler" in err and f"127.0.0.1:{port}" in err and "Traceback" not in err
    assert main(["run", "paper_open_loop", "--ship-fmus"]) == 2
    assert "--ship-fmus needs --scheduler" in capsys.readouterr().err


def test_export_ssp_of_a_sweep_needs_a_combination(tmp_path, capsys):
    out = tmp_path / "ol.ssp"
    assert main(["export-ssp", "paper_open_loop", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "[sweep]" in err and "plant.theta_R_start" in err and "--combination K" in err and "0..3" in err
    assert not out.exists()
    assert main(["export-ssp", "paper_open_loop", "-o", str(out), "--combination", "4"]) == 2
    assert "out of range" in capsys.readouterr().err and not out.exists()


def test_export_ssp_writes_the_chosen_combination(tmp_path, capsys):
    from vsj_cosim.system.scenario import load_scenario
    from vsj_cosim.interop.ssp import load_ssp

    label, combo = load_scenario(SCEN / "paper_open_loop.toml").combinations()[2]
    theta = combo.system.instances["plant"].parameters["theta_R_start"]
    out = tmp_path / "ol.ssp"
    assert main(["export-ssp", "paper_open_loop", "-o", str(out), "--combination", "2"]) == 0
    text = capsys.readouterr().out
    assert f"combination 2 of 4 ({label})" in text and f"plant.theta_R_start = {theta!r}" in text
    exported = load_ssp(out)
    assert exported.system.instances["plant"].parameters["theta_R_start"] == theta
    assert theta != load_scenario(SCEN / "paper_open_loop.toml").system.instances["plant"].parameters.get("theta_R_start")
    assert main(["export-ssp", "paper_sine", "-o", str(tmp_path / "s.ssp"), "--combination", "1"]) == 2
    assert "no [sweep]" in capsys.readouterr().err
