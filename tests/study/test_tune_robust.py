"""`vsj-cosim tune --robust`: the objective over an uncertainty set (named corner cases, or a fixed seeded sample
set of [uncertainty]), on a problem whose robust optimum is known in closed form.

Two constant sources: a.y = x (varied, a.offset) and b.y = u (uncertain, b.offset); the metric is the
tracking error |x - u| / u. Over cases u_1 < ... < u_n:
- worst: max_i |x - u_i| / u_i is smallest where (x - u_1) / u_1 = (u_n - x) / u_n, at the harmonic-type mean
  x* = 2 u_1 u_n / (u_1 + u_n), with the value (u_n - u_1) / (u_1 + u_n);
- mean over {1, 3}: (|x - 1| + |x - 3| / 3) / 2 falls with slope -2/3 below x = 1 and rises with 1/3 above,
  so x* = 1, value 1/3;
- p50 over {1, 2, 3}: on [2, 3] the median is max(|x - 2| / 2, (3 - x) / 3), smallest at x* = 2.4, value 0.2.

Tolerances: Nelder-Mead stops when its simplex is below xtol = 1e-4 on the unit cube, i.e. 3.5e-4 in x for
bounds [0.5, 4]; the best vertex lies within about one simplex size of the minimizer of these V-shaped
functions, so x* is asserted within 2 * 3.5e-4, and the objective within that times the steeper slope
(1 / u_1 <= 1 here).
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from page_tables import read_page
from vsj_cosim.cli import main
from vsj_cosim.study.montecarlo import draw
from vsj_cosim.system.scenario import load_scenario

X_TOL = 2 * 1e-4 * (4.0 - 0.5)
VEE = """name = "vee"
[experiment]
stop_time = 0.002
step = 0.001
[instances.a]
fmu = "VSJSignal"
parameters = { mode = "constant", offset = 2.5 }
[instances.b]
fmu = "VSJSignal"
parameters = { mode = "constant", offset = 2.0 }
[[metrics]]
kind = "tracking"
name = "gap"
signal = "a.y"
reference = "b.y"
[uncertainty]
"b.offset" = { dist = "uniform", lo = 1.0, hi = 3.0 }
"""


@pytest.fixture
def vee(tmp_path: Path) -> Path:
    f = tmp_path / "vee.toml"
    f.write_text(VEE)
    return f


def tune(vee: Path, out: Path, *extra: str) -> dict:
    assert main(["tune", str(vee), "--vary", "a.offset=0.5:4", "--objective", "gap.mean", "--out", str(out),
                 *extra]) == 0
    return json.loads((out / "history.json").read_text())


def test_worst_case_over_corner_cases(vee, tmp_path):
    h = tune(vee, tmp_path / "o", "--robust", "--case", "lo:b.offset=1.0", "--case", "hi:b.offset=3.0")
    x = h["best"]["params"]["a.offset"]
    assert abs(x - 1.5) < X_TOL
    assert 0.5 <= h["best"]["objective"] < 0.5 + X_TOL
    assert h["robust"] == "worst" and h["cases"] == [{"name": "lo", "values": {"b.offset": 1.0}},
                                                     {"name": "hi", "values": {"b.offset": 3.0}}]
    # every evaluation records every case's value, each |x - u| / u (constant signals; the metric is a mean over
    # the 3 samples of the run, which rounds to within a few ulp of the one value)
    for row in h["history"]:
        x = row["params"]["a.offset"]
        cases = {name: c["objective"] for name, c in row["cases"].items()}
        assert cases == pytest.approx({"lo": abs(x - 1.0) / 1.0, "hi": abs(x - 3.0) / 3.0}, rel=1e-14)
        assert row["objective"] == max(cases.values())
    head = (tmp_path / "o" / "history.csv").read_text().splitlines()[0]
    assert "case lo" in head and "case hi" in head
    tuned = (tmp_path / "o" / "vee_tuned.toml").read_text()
    assert "worst over 2 cases" in tuned
    # the page: each case's objective at the best point, the worst one marked
    cases = read_page(tmp_path / "o" / "report.html").table("cases")
    shown = {r[0].text: float(r[2].attrs["data-v"]) for r in cases.body()}
    assert shown == {name: c["objective"] for name, c in h["best"]["cases"].items()}
    worst = max(shown, key=shown.get)
    assert [r[0].text for r, cls in zip(cases.rows, cases.row_classes) if cls == "worst"] == [worst]


def test_mean_over_corner_cases(vee, tmp_path):
    h = tune(vee, tmp_path / "o", "--robust", "mean", "--case", "lo:b.offset=1.0", "--case", "hi:b.offset=3.0")
    assert abs(h["best"]["params"]["a.offset"] - 1.0) < X_TOL
    assert h["best"]["objective"] == pytest.approx(1 / 3, abs=X_TOL)


def test_median_over_three_cases(vee, tmp_path):
    h = tune(vee, tmp_path / "o", "--robust", "p50", "--start", "a.offset=2.2",
             *[arg for u in (1, 2, 3) for arg in ("--case", f"u{u}:b.offset={u}.0")])
    assert abs(h["best"]["params"]["a.offset"] - 2.4) < X_TOL
    assert h["best"]["objective"] == pytest.approx(0.2, abs=X_TOL)


def test_worst_case_over_uncertainty_samples_uses_one_fixed_sample_set(vee, tmp_path):
    """Without --case: --samples draws of [uncertainty] with --seed, the very draws of run --monte-carlo (common
    random numbers: the same cases at every evaluation); the optimum is the closed form over those draws."""
    h = tune(vee, tmp_path / "o", "--robust", "worst", "--samples", "8", "--seed", "2")
    sc = load_scenario(vee)
    u = draw(sc.study.uncertainty, 8, seed=2)["b.offset"]
    assert [c["values"]["b.offset"] for c in h["cases"]] == u
    assert all(set(row["cases"]) == {c["name"] for c in h["cases"]} for row in h["history"])
    lo, hi = min(u), max(u)
    assert abs(h["best"]["params"]["a.offset"] - 2 * lo * hi / (lo + hi)) < X_TOL
    assert h["best"]["objective"] == pytest.approx((hi - lo) / (lo + hi), abs=X_TOL / lo)


def test_global_robust_search_does_not_depend_on_the_worker_count(vee, tmp_path):
    common = ["--robust", "--samples", "4", "--method", "global", "--max-evals", "24", "--popsize", "4"]
    one = tune(vee, tmp_path / "one", *common, "--jobs", "1")
    two = tune(vee, tmp_path / "two", *common, "--jobs", "2")
    strip = [{k: v for k, v in row.items() if k != "seconds"} for row in one["history"]]
    assert strip == [{k: v for k, v in row.items() if k != "seconds"} for row in two["history"]]


@pytest.mark.parametrize("args,expected", [
    (["--case", "lo:b.offset=1.0"], "--case and --samples need --robust"),
    (["--robust", "p0"], "expected worst, mean or pNN"),
    (["--robust", "median"], "expected worst, mean or pNN"),
    (["--robust", "--case", "lo"], "expected NAME:INST.VAR=VALUE"),
    (["--robust", "--case", "lo:c.offset=1"], "unknown instance 'c'"),
    (["--robust", "--case", "lo:b.ofset=1"], "has no variable 'ofset'"),
    (["--robust", "--case", "lo:b.mode=\"cube\""], "'cube' is not an item"),
    (["--robust", "--case", "lo:b.offset=1", "--case", "lo:b.offset=2"], "the same name"),
    (["--robust", "--case", "lo:a.offset=1"], "a.offset is both varied"),
    (["--robust", "--samples", "0"], "--samples must be >= 1"),
    (["--robust", "--case", "lo:b.offset=1", "--samples", "3"], "with --case the cases are the set"),
])
def test_bad_robust_options_exit_2(vee, tmp_path, capsys, args, expected):
    argv = ["tune", str(vee), "--vary", "a.offset=0.5:4", "--objective", "gap.mean", "--out", str(tmp_path / "o")]
    assert main(argv + args) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err


def test_robust_without_uncertainty_or_cases_is_refused(tmp_path, capsys):
    f = tmp_path / "v.toml"
    f.write_text(VEE.split("[uncertainty]")[0])
    assert main(["tune", str(f), "--vary", "a.offset=0.5:4", "--objective", "gap.mean", "--robust",
                 "--out", str(tmp_path / "o")]) == 2
    assert "lacks (add the section, or give --case" in capsys.readouterr().err


def test_an_evaluation_keeps_the_input_tables(tmp_path):
    """Problem.scenario_at copies each instance whole (it once rebuilt them from four fields and dropped the
    input table): a tuned scenario with `inputs = "x.csv"` runs with its table."""
    from vsj_cosim.study.tune_eval import Problem

    (tmp_path / "in.csv").write_text("time,tau_L\n0,1.5\n")
    f = tmp_path / "p.toml"
    f.write_text('[experiment]\nstop_time = 0.002\nstep = 0.001\n[instances.plant]\nfmu = "VSJPlant"\n'
                 'inputs = "in.csv"\n')
    sc = load_scenario(f)
    copy = Problem([sc], [], [], []).scenario_at(0, [])
    assert copy.system.instances["plant"].input_table is sc.system.instances["plant"].input_table is not None
    assert copy.system.instances["plant"].inputs == sc.system.instances["plant"].inputs


def test_local_robust_search_runs_its_cases_in_parallel_with_the_same_result(vee, tmp_path, monkeypatch):
    """With --jobs 2 a local search spreads each point's cases over two processes; the history is the serial
    one (each case's runs depend only on the point and the case)."""
    from vsj_cosim.study import tune as tune_module

    pooled = []
    evaluate = tune_module._CasePool.evaluate
    monkeypatch.setattr(tune_module._CasePool, "evaluate", lambda pool, x: pooled.append(x) or evaluate(pool, x))
    common = ["--robust", "--samples", "4", "--max-evals", "30"]
    one = tune(vee, tmp_path / "one", *common, "--jobs", "1")
    assert not pooled
    two = tune(vee, tmp_path / "two", *common, "--jobs", "2")
    assert len(pooled) == len(two["history"])  # every point's cases went through the pool
    strip = [{k: v for k, v in row.items() if k != "seconds"} for row in one["history"]]
    assert strip == [{k: v for k, v in row.items() if k != "seconds"} for row in two["history"]]


def test_constraints_combine_over_the_cases_on_their_own_side(vee):
    """Three cases' metric values, given: a <= constraint takes the largest (worst) or the NN-th percentile, a
    >= constraint the smallest or the (100 - NN)-th; the objective the largest case objective."""
    from vsj_cosim.study import tune_spec
    from vsj_cosim.study.tune_eval import Problem

    sc = load_scenario(vee)
    terms = tune_spec.parse_objective("gap.mean", [sc])
    upper = tune_spec.parse_constraint("gap.max<=0.5", [sc])
    lower = tune_spec.parse_constraint("gap.rms>=0.2", [sc])
    cases = [tune_spec.Case(f"c{k}", {0: {"b.offset": float(k + 1)}}) for k in range(3)]
    runs = [({(0, 0, "mean"): m, (0, 0, "max"): mx, (0, 0, "rms"): r}, 0, []) for m, mx, r in
            ((0.1, 0.3, 0.25), (0.4, 0.6, 0.1), (0.2, 0.45, 0.3))]
    worst = Problem([sc], [], terms, upper + lower, cases=cases, robust="worst").combine_cases([], runs, 0.0)
    assert worst.objective == 0.4
    assert worst.constraints == {"gap.max<=0.5": 0.6, "gap.rms>=0.2": 0.1}
    assert worst.violation == pytest.approx((0.6 - 0.5) / 0.5 + (0.2 - 0.1) / 0.2)
    p90 = Problem([sc], [], terms, upper + lower, cases=cases, robust="p90").combine_cases([], runs, 0.0)
    # numpy's linear percentile of three values: p90 of (0.3, 0.45, 0.6) is 0.45 + 0.8 * 0.15; p10 of
    # (0.1, 0.25, 0.3) is 0.1 + 0.2 * 0.15
    assert p90.constraints["gap.max<=0.5"] == pytest.approx(0.57)
    assert p90.constraints["gap.rms>=0.2"] == pytest.approx(0.13)
    assert set(p90.cases) == {"c0", "c1", "c2"} and p90.cases["c1"]["objective"] == 0.4
    failed = Problem([sc], [], terms, [], cases=cases).combine_cases([], [runs[0], ({}, 0, ["boom"]), runs[2]], 0.0)
    assert failed.failed and "case c1: boom" in failed.error
