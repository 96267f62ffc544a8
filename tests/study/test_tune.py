"""`vsj-cosim tune`: it recovers a known optimum on a third-party FMU (pythonfmu Lag, closed form), its
tuned scenario reproduces the reported objective bit for bit, constraints hold at the reported best,
results do not depend on the number of worker processes, and bad options exit 2 with one line."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from conftest import ROOT
from page_tables import read_page
from vsj_cosim.cli.app import main
from vsj_cosim.master.run import run_scenario
from vsj_cosim.study.metrics import evaluate_all
from vsj_cosim.system.scenario import load_scenario

SINE = ROOT / "scenarios" / "paper_sine.toml"
U, TAU_TRUE, T_END = 2.0, 0.25, 0.25
TARGET = U * (1.0 - math.exp(-T_END / TAU_TRUE))  # the lag's exact value at T_END for the true tau


def lag_scenario(path: Path, lag_fmu: Path, tau: float = 1.5) -> Path:
    """Lag y' = (u - y)/tau with u = 2 held: y(t) = 2 (1 - exp(-t/tau)) exactly at every step (pythonfmu_models)."""
    path.write_text(f"""
name = "lag_fit"
record = ["lag.y"]
[experiment]
stop_time = {T_END!r}
step = 0.005
[instances.lag]
fmu = "{lag_fmu}"
parameters = {{ u = {U!r}, tau = {tau!r} }}
[[metrics]]
kind = "final_value"
name = "end"
signal = "lag.y"
target = {TARGET!r}
[[metrics]]
kind = "value_at"
name = "early"
signal = "lag.y"
time = 0.05
""")
    return path


def rerun_metric(path: Path, name: str, quantity: str) -> float:
    sc = load_scenario(path)
    metrics = {m.name: m.values for m in evaluate_all(sc.study.metrics, run_scenario(sc))}
    return metrics[name][quantity]


def history(out: Path) -> dict:
    return json.loads((out / "history.json").read_text())


def test_tunes_the_time_constant_of_a_pythonfmu_lag(lag_fmu, tmp_path, capsys):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    out = tmp_path / "out"
    code = main(["tune", str(sc), "--vary", "lag.tau=0.01:10:log", "--objective", "end.relative_error",
                 "--max-evals", "80", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    h = history(out)
    tau = h["best"]["params"]["lag.tau"]
    assert abs(tau / TAU_TRUE - 1) < 1e-3, tau
    assert h["history"][0]["params"]["lag.tau"] == 1.5  # the scenario's own value, exactly
    assert len(h["history"]) <= 80
    tuned = out / "lag_fit_tuned.toml"
    assert rerun_metric(tuned, "end", "relative_error") == h["best"]["objective"]  # bit for bit
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert len(rows) == len(h["history"]) and float(rows[0]["lag.tau"]) == 1.5
    assert (out / "convergence.png").stat().st_size > 1000
    # the page's convergence chart: history.json's objectives in % (a relative error, a fraction) at whole
    # evaluation numbers, and the best feasible so far, recomputed here as a running minimum
    page = read_page(out / "report.html")
    (chart,) = page.charts()
    assert chart["xint"] and chart["t"] == list(range(1, len(h["history"]) + 1))
    assert chart["ylabel"].startswith("objective [%]")
    points, best = chart["series"]  # every evaluation feasible (no constraint): no second set of points
    assert points["y"] == [100 * row["objective"] for row in h["history"]]
    assert best["y"] == [min(points["y"][:k + 1]) for k in range(len(points["y"]))]
    marked = [r for r, cls in zip(page.table("history").rows, page.table("history").row_classes) if cls == "best"]
    assert [int(marked[0][0].text)] == [h["best"]["eval"]] and len(marked) == 1
    assert page.table("best").body()[0][2].text == repr(tau)


def test_a_constraint_holds_at_the_reported_best(lag_fmu, tmp_path, capsys):
    """early.value <= y(0.05) at tau = 0.4 forces tau >= 0.4: the constrained optimum is that bound."""
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    bound = U * (1.0 - math.exp(-0.05 / 0.4))
    out = tmp_path / "out"
    code = main(["tune", str(sc), "--vary", "lag.tau=0.01:10:log", "--objective", "end.relative_error",
                 "--constraint", f"early.value<={bound!r}", "--max-evals", "120", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    h = history(out)
    best = h["best"]
    assert best["feasible"] and best["constraints"][f"early.value<={bound:g}"] <= bound
    assert 0.4 <= best["params"]["lag.tau"] < 0.4 * 1.01
    assert any(not e["feasible"] for e in h["history"])  # the search did see the infeasible side
    assert rerun_metric(out / "lag_fit_tuned.toml", "early", "value") <= bound


def test_tuned_controller_scenario_reproduces_the_objective(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["tune", str(SINE), "--stop-time", "0.4", "--vary", "controller.pid.Kp=0.5:10:log",
                 "--vary", "controller.pid.Ki=5:500:log", "--objective", "tracking.mean", "--max-evals", "25",
                 "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    h = history(out)
    assert len(h["history"]) <= 25 and h["best"]["objective"] < h["history"][0]["objective"]
    tuned = out / "paper_sine_tuned.toml"
    assert "vsj-cosim tune" in load_scenario(tuned).study.notes[-1]
    assert rerun_metric(tuned, "stiffness tracking |K - K_e|/K_e", "mean") == h["best"]["objective"]


def test_global_search_does_not_depend_on_the_worker_count(tmp_path, lag_fmu):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    runs = {}
    for label, extra in (("one", ["--jobs", "1"]), ("two", ["--jobs", "2"]), ("seed", ["--jobs", "1", "--seed", "5"])):
        out = tmp_path / label
        assert main(["tune", str(sc), "--vary", "lag.tau=0.01:10:log", "--vary", "lag.u=1:3",
                     "--objective", "end.relative_error", "--method", "global", "--popsize", "4", "--max-evals", "30",
                     "--out", str(out), *extra]) == 0
        runs[label] = [(e["params"], e["objective"]) for e in history(out)["history"]]
    assert runs["one"] == runs["two"] and len(runs["one"]) == 30
    assert runs["seed"] != runs["one"]


def test_powell_and_multiple_scenarios_with_the_max(lag_fmu, tmp_path):
    """Two copies of the lag with different targets: the max objective balances them (tau between both)."""
    a = lag_scenario(tmp_path / "a.toml", lag_fmu)
    b = tmp_path / "b.toml"
    b.write_text(a.read_text().replace('"lag_fit"', '"lag_far"').replace(f"target = {TARGET!r}",
                                                                          f"target = {0.9 * TARGET!r}"))
    out = tmp_path / "out"
    assert main(["tune", str(a), str(b), "--vary", "lag.tau=0.01:10:log", "--objective", "end.relative_error",
                 "--combine", "max", "--method", "powell", "--max-evals", "60", "--out", str(out)]) == 0
    best = history(out)["best"]
    ta, tb = best["terms"]["lag_fit:end.relative_error"], best["terms"]["lag_far:end.relative_error"]
    assert abs(ta - tb) < 1e-3 * max(ta, tb) and best["objective"] == max(ta, tb)
    assert (out / "lag_fit_tuned.toml").is_file() and (out / "lag_far_tuned.toml").is_file()


@pytest.mark.parametrize("args, expected", [
    (["--vary", "controller.pid.Kpx=1:2"], "instance 'controller' (VSJStiffnessController.fmu) has no variable 'pid.Kpx' (did you mean pid.Kp"),
    (["--vary", "controller.Kp=1:2"], "has no variable 'Kp' (did you mean pid.Kp"),
    (["--vary", "ctrl.pid.Kp=1:2"], "unknown instance 'ctrl' (instances: controller, dist, kref, plant)"),
    (["--vary", "controller.pid.Kp=2:1"], "the lower bound 2 must be below the upper bound 1"),
    (["--vary", "controller.pid.Kp=2:2"], "must be below"),
    (["--vary", "controller.pid.Kp=0:1:log"], "a log scale needs a positive lower bound, got 0"),
    (["--vary", "controller.pid.Kp=1:2:lin"], "expected bounds LO:HI or LO:HI:log"),
    (["--vary", "controller.mode=1:2"], "only Real variables can be tuned"),
    (["--vary", "controller.K_est=1:2"], "only parameters and input start values can be tuned"),
    (["--vary", "controller.pid.Kp=1:2", "--objective", "trackin.mean"], "unknown metric 'trackin'"),
    (["--vary", "controller.pid.Kp=1:2", "--objective", "tracking.median"], "has no quantity 'median'"),
    (["--vary", "controller.pid.Kp=1:2", "--constraint", "step.overshoot<=0.1"], "unknown metric 'step'"),
    (["--vary", "controller.pid.Kp=1:2", "--constraint", "tracking.max=0.1"], "expected [SCENARIO:]METRIC"),
    # issue 25's probes: each was a traceback, a 24 GB allocation or a file outside --out
    (["--vary", "controller.pid.Kp=1:2", "--popsize", "100000000"], "--popsize must be between 2 and 1000"),
    (["--vary", "controller.pid.Kp=1:2", "--seed", "-1"], "--seed must be >= 0"),
    (["--vary", "controller.pid.Kp=1:2", "--suffix", "/../../../evil"], "--suffix '/../../../evil': only letters"),
])
def test_bad_options_exit_2_with_one_line(args, expected, tmp_path, capsys):
    argv = ["tune", str(SINE), *args, "--max-evals", "2", "--out", str(tmp_path)]
    if "--objective" not in args:
        argv += ["--objective", "tracking.mean"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "history.json").exists()


def test_an_out_that_is_a_file_is_refused_before_the_search(tmp_path, capsys):
    """Issue 25's probe: found only after the whole search (traceback, the results lost)."""
    a_file = tmp_path / "file"
    a_file.write_text("mine")
    assert main(["tune", str(SINE), "--vary", "controller.pid.Kp=1:2", "--objective", "tracking.mean",
                 "--max-evals", "2", "--out", str(a_file)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "is a file" in err and "tune " not in capsys.readouterr().out
    assert a_file.read_text() == "mine"


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_global_search_on_a_dask_cluster_equals_the_local_one(tmp_path, lag_fmu):
    distributed = pytest.importorskip("distributed")
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    common = ["tune", str(sc), "--vary", "lag.tau=0.01:10:log", "--objective", "end.relative_error",
              "--method", "global", "--popsize", "4", "--max-evals", "12"]
    assert main([*common, "--jobs", "1", "--out", str(tmp_path / "local")]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        assert main([*common, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "dask")]) == 0
    local, remote = (history(tmp_path / k)["history"] for k in ("local", "dask"))
    assert [(e["params"], e["objective"]) for e in local] == [(e["params"], e["objective"]) for e in remote]


def test_progress_only_on_a_terminal():
    """One progress line for both searches (cli/commands/search.py): tune's with its budget, rate and
    time left; fit's without a budget, showing the lowest cost of those it was given."""
    import io

    from vsj_cosim.cli.commands.search import SearchProgress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    quiet, tty = io.StringIO(), Tty()
    for stream in (quiet, tty):
        bar = SearchProgress("tune", "eval", "eval", "best", stream)
        bar(10, 0.0123, 100, 2.0)
        bar.done()
    assert quiet.getvalue() == ""
    assert "eval 10/100" in tty.getvalue() and "best 0.0123" in tty.getvalue() and "5.0 eval/s" in tty.getvalue()
    assert "eta 18 s" in tty.getvalue()
    ticks = iter([0.0, 1.0, 2.0])  # seconds: each call is a redraw apart
    fit = Tty()
    bar = SearchProgress("fit", "simulation", "sim", "lowest cost", fit, clock=lambda: next(ticks))
    bar(1, 3.5)
    bar(2, 7.0)  # a worse point: the line keeps the lowest
    assert fit.getvalue().endswith("\rfit: simulation 2  lowest cost 3.5  1.0 sim/s ") and "eta" not in fit.getvalue()


def test_an_interrupted_search_keeps_what_it_evaluated(lag_fmu, tmp_path, monkeypatch, capsys):
    from vsj_cosim.study import tune_eval

    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    real = tune_eval.Problem.evaluate
    calls = []

    def evaluate(self, x, **kwargs):
        calls.append(x)
        if len(calls) == 6:
            raise KeyboardInterrupt
        return real(self, x, **kwargs)

    monkeypatch.setattr(tune_eval.Problem, "evaluate", evaluate)
    out = tmp_path / "out"
    assert main(["tune", str(sc), "--vary", "lag.tau=0.01:10:log", "--objective", "end.relative_error",
                 "--max-evals", "50", "--out", str(out)]) == 130
    h = history(out)
    assert h["stopped"] == "interrupted" and len(h["history"]) == 5
    assert "interrupted" in capsys.readouterr().err
