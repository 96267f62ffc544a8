"""`vsj-cosim run SCENARIO --monte-carlo N --seed S` end to end: reproducible, montecarlo.json's statistics are
those of samples.csv, the sampled values really reach the FMUs (read back from the results), a failing sample is
recorded with its reason and the others kept, and misuse is refused with a clear message (exit status 2)."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from vsj_cosim.cli import main
from vsj_cosim.output.results import read_csv
from vsj_cosim.resources import shipped_scenarios

TRACKING = "stiffness tracking |K - K_e|/K_e"


def rows(folder: Path) -> list[dict]:
    with open(folder / "samples.csv", newline="") as f:
        return list(csv.DictReader(f))


def column(table: list[dict], prefix: str) -> list[str]:
    key = next(k for k in table[0] if k == prefix or k.startswith(prefix + " ["))
    return [r[key] for r in table]


@pytest.fixture(scope="module")
def shipped_runs(tmp_path_factory) -> tuple[Path, Path]:
    """The command of issue 21 twice, into two folders (the second without figures)."""
    base = tmp_path_factory.mktemp("mc")
    first, second = base / "a", base / "b"
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", "24", "--seed", "3", "--out", str(first), "-q"]) == 0
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", "24", "--seed", "3", "--out", str(second), "-q",
                 "--no-plot", "--jobs", "1"]) == 0
    return first, second


def test_same_seed_same_samples_and_results(shipped_runs):
    """Run in parallel with figures, and serially without: samples.csv and montecarlo.json are the same bytes."""
    a, b = shipped_runs
    assert (a / "samples.csv").read_text() == (b / "samples.csv").read_text()
    assert (a / "montecarlo.json").read_text() == (b / "montecarlo.json").read_text()
    data = json.loads((a / "montecarlo.json").read_text())
    assert (data["samples"], data["seed"], data["completed"], data["failed"]) == (24, 3, 24, [])
    assert any(p.name.startswith("hist_") for p in a.iterdir())
    assert not any(p.name.startswith("hist_") for p in b.iterdir())


def test_statistics_match_samples_csv(shipped_runs):
    """Recomputed here with numpy from the CSV's text (repr of each double: it reads back exactly). The bootstrap
    interval is checked against what it estimates: it holds the mean, and its width is about that of the normal
    interval 2 * 1.96 s / sqrt(n) -- within 30 %: for n = 24 the bootstrap's own sqrt((n-1)/n) shrink is 2 %,
    its resampling noise with 2000 resamples a few %, and a skewed metric (the drive reading splits the samples
    into two groups) makes the percentile interval asymmetric by up to about 20 % of its width."""
    a, _b = shipped_runs
    table = rows(a)
    stats = json.loads((a / "montecarlo.json").read_text())["metrics"]
    for quantity in ("mean", "rms", "max"):
        x = np.array([float(v) for v in column(table, f"{TRACKING}.{quantity}")])
        st = stats[f"{TRACKING}.{quantity}"]
        assert st["n"] == 24 and st["unit"] == "1"
        assert st["mean"] == pytest.approx(np.mean(x), rel=1e-15)
        assert st["std"] == pytest.approx(np.std(x, ddof=1), rel=1e-12)
        for key, q in (("p05", 5), ("p50", 50), ("p95", 95)):
            assert st[key] == pytest.approx(np.percentile(x, q), rel=1e-15)
        lo, hi = st["ci95"]
        assert lo < st["mean"] < hi
        assert (hi - lo) == pytest.approx(2 * 1.96 * np.std(x, ddof=1) / math.sqrt(24), rel=0.3)
    # what was drawn, beside what was asked for: the same numbers as the CSV's columns
    params = json.loads((a / "montecarlo.json").read_text())["parameters"]
    for key in ("plant.adjMotor.J", "plant.clamp.f", "plant.adjGear.backlash", "plant.spring.E", "plant.spring.d_T"):
        x = np.array([float(v) for v in column(table, key)])
        assert params[key]["drawn"]["mean"] == pytest.approx(np.mean(x), rel=1e-15)
        assert params[key]["drawn"]["std"] == pytest.approx(np.std(x, ddof=1), rel=1e-12)
    readings = column(table, "plant.adjMotor.ratingAt")
    assert params["plant.adjMotor.ratingAt"]["drawn"]["counts"] == {r: readings.count(r)
                                                                   for r in ("motorShaft", "gearboxOutput")}


def test_sampled_values_are_recorded_and_applied(shipped_runs, tmp_path):
    """The shipped file with the uncertain parameters and a calculated parameter recorded: each sample's
    results.csv holds the very values of samples.csv (read back from the FMU), the motor's torque limit is the
    closed form of the drawn rating reading (0.2 N.m at the shaft, or 0.2 / (19 * 0.8) N.m behind the gearbox),
    and recording more changes neither the samples nor the metrics."""
    src = (shipped_scenarios() / "rated_sine_uncertain.toml").read_text()
    keys = ["plant.adjMotor.ratingAt", "plant.adjMotor.J", "plant.clamp.f", "plant.adjGear.backlash",
            "plant.spring.E", "plant.spring.d_T"]
    extra = ", ".join(f'"{k}"' for k in keys + ["plant.adjMotor.tau_max"])
    f = tmp_path / "rec.toml"
    f.write_text(src.replace('record = ["plant.w_Rm",', f'record = [{extra}, "plant.w_Rm",', 1))
    out = tmp_path / "out"
    assert main(["run", str(f), "--monte-carlo", "24", "--seed", "3", "--out", str(out), "-q", "--no-plot"]) == 0
    table = rows(out)
    shipped = rows(shipped_runs[0])
    assert table == shipped
    readings = set()
    for r in table:
        folder = out / f"sample_{int(r['sample']):02d}"
        _t, values, _u = read_csv(folder / "results.csv")
        for key in keys[1:]:
            assert values[key][0] == float(column([r], key)[0]), key
        reading = {1: "motorShaft", 2: "gearboxOutput"}[int(values["plant.adjMotor.ratingAt"][0])]
        assert reading == r["plant.adjMotor.ratingAt"]
        readings.add(reading)
        tau_max = 0.2 if reading == "motorShaft" else 0.2 / (19 * 0.8)
        assert values["plant.adjMotor.tau_max"][0] == pytest.approx(tau_max, rel=1e-12)
        metrics = json.loads((folder / "metrics.json").read_text())
        assert any("Monte Carlo sample" in note for note in metrics["notes"])
    assert readings == {"motorShaft", "gearboxOutput"}  # 24 fair draws: both (P of one only: 2 * 2^-24)


SIGNAL = """name = "sig_mc"
[experiment]
stop_time = 0.01
step = 0.001
[instances.sig]
fmu = "VSJSignal"
parameters = { mode = "constant", offset = 2.0, stepTime = 0.0, stepHeight = 10.0 }
[[metrics]]
kind = "value_at"
name = "y"
signal = "sig.y"
time = 0.01
[uncertainty]
"sig.offset" = { dist = "uniform", rel = 0.5, note = "1 .. 3" }
"sig.mode" = { dist = "choice", values = ["constant", "step"], weights = [1, 3] }
"""


def test_signal_output_is_the_drawn_value(tmp_path):
    """A signal source as oracle: y = offset (constant) or offset + stepHeight (step, stepTime 0), so every
    sample's metric is the closed form of its own drawn values."""
    f = tmp_path / "s.toml"
    f.write_text(SIGNAL)
    assert main(["run", str(f), "--monte-carlo", "40", "--seed", "9", "--out", str(tmp_path / "o"), "-q"]) == 0
    table = rows(tmp_path / "o")
    assert len(table) == 40 and {r["sig.mode"] for r in table} == {"constant", "step"}
    for r in table:
        offset = float(r["sig.offset"])
        assert 1.0 <= offset <= 3.0
        assert float(r["y.value"]) == offset + (10.0 if r["sig.mode"] == "step" else 0.0)
    text = (tmp_path / "o" / "scenario.resolved.toml").read_text()
    assert "[uncertainty" in text and "lo = 1.0" in text and "hi = 3.0" in text


FAILING = """name = "crank_mc"
[experiment]
stop_time = 0.01
step = 0.001
[instances.plant]
fmu = "VSJPlant"
[[metrics]]
kind = "final_value"
name = "crank"
signal = "plant.theta_R"
[uncertainty]
"plant.theta_R_start" = { dist = "uniform", lo = 1.9, hi = 2.4 }
"""


def test_a_failing_sample_is_recorded_and_the_others_kept(tmp_path, capsys):
    """theta_R_start below the crank's end stop (2.0944 rad) is refused by the FMU at initialization: those
    samples are failed with the FMU's reason, the others complete, and the statistics are theirs alone."""
    f = tmp_path / "s.toml"
    f.write_text(FAILING)
    out = tmp_path / "o"
    assert main(["run", str(f), "--monte-carlo", "12", "--seed", "1", "--out", str(out), "-q"]) == 1
    err = capsys.readouterr().err
    table = rows(out)
    starts = [float(v) for v in column(table, "plant.theta_R_start")]
    below = [s < 2.0943951023931953 for s in starts]
    assert any(below) and not all(below)  # P(below) = 0.39 a draw: 12 draws miss one side with P 3e-3
    for r, low in zip(table, below):
        assert r["status"] == ("failed" if low else "complete")
        if low:
            assert "crank end stops" in r["error"] and r["crank.value [rad]"] == ""
        else:
            assert float(r["crank.value [rad]"]) == float(r["plant.theta_R_start [rad]"])  # at rest, no torque
    data = json.loads((out / "montecarlo.json").read_text())
    assert data["completed"] == below.count(False) == data["metrics"]["crank.value"]["n"]
    assert [x["sample"] for x in data["failed"]] == [i + 1 for i, low in enumerate(below) if low]
    assert "crank end stops" in err


@pytest.mark.parametrize("args,fragment", [
    (["paper_sine", "--monte-carlo", "4"], "--monte-carlo needs an [uncertainty] section"),
    (["rated_sine_uncertain", "--seed", "3"], "--seed applies to --monte-carlo"),
    (["rated_sine_uncertain", "--monte-carlo", "0"], "--monte-carlo must be >= 1"),
    (["rated_sine_uncertain", "--monte-carlo", "2", "--seed", "-1"], "--seed must be >= 0"),
    (["rated_sine_uncertain", "--monte-carlo", "2", "--real-time"], "--real-time"),
    (["paper_open_loop", "--monte-carlo", "2"], "[uncertainty]"),
    (["rated_sine_uncertain", "--monte-carlo", "10001"], "--monte-carlo: 10001 samples are more than the limit"),
])
def test_misuse_is_refused(args, fragment, capsys, tmp_path):
    assert main(["run", *args, "--out", str(tmp_path / "o")]) == 2
    assert fragment in capsys.readouterr().err


def test_sweep_and_monte_carlo_do_not_mix(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SIGNAL.replace("[uncertainty]", '[sweep]\nparameters = { "sig.stepHeight" = [1.0, 2.0] }\n'
                                                 "[uncertainty]"))
    assert main(["run", str(f), "--monte-carlo", "2", "--out", str(tmp_path / "o")]) == 2
    assert "remove the [sweep]" in capsys.readouterr().err


def test_a_plain_run_uses_the_nominal_values(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SIGNAL)
    assert main(["run", str(f), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    assert "this run uses the nominal values" in capsys.readouterr().out
    assert read_csv(tmp_path / "o" / "results.csv")[1]["sig.y"][-1] == 2.0


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_dask_gives_the_local_samples_and_statistics(tmp_path):
    """The same Monte Carlo on a Dask LocalCluster (--scheduler): the same samples.csv and montecarlo.json."""
    distributed = pytest.importorskip("distributed")
    f = tmp_path / "s.toml"
    f.write_text(SIGNAL)
    local, remote = tmp_path / "local", tmp_path / "dask"
    assert main(["run", str(f), "--monte-carlo", "6", "--seed", "2", "--out", str(local), "-q", "--no-plot"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as lc:
        assert main(["run", str(f), "--monte-carlo", "6", "--seed", "2", "--out", str(remote), "-q", "--no-plot",
                     "--scheduler", lc.scheduler_address]) == 0
    assert (local / "samples.csv").read_text() == (remote / "samples.csv").read_text()
    assert (local / "montecarlo.json").read_text() == (remote / "montecarlo.json").read_text()


def test_a_sample_folder_reruns_that_sample(shipped_runs):
    """A sample's scenario.resolved.toml is the nominal file with the drawn values and no [uncertainty]: run
    alone it gives that sample's metric bit for bit (the values are written as repr)."""
    from vsj_cosim.master.run import run_scenario
    from vsj_cosim.study.metrics import evaluate_all
    from vsj_cosim.system.scenario import load_scenario

    a, _b = shipped_runs
    row = rows(a)[6]
    sc = load_scenario(a / "sample_07" / "scenario.resolved.toml")
    assert not sc.study.uncertainty
    values = evaluate_all(sc.study.metrics, run_scenario(sc))[0].values
    assert values["mean"] == float(column([row], f"{TRACKING}.mean")[0])
