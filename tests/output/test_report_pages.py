"""The Monte Carlo run's report.html, against the files beside it: its statistics are those numpy computes from
samples.csv, each one judged against the bound the samples' metrics.json state, "within" counts the samples whose
metrics.json says pass, each histogram holds every completed sample in the PNG's bins, every sample's row links
its folder; the page is self-contained and its script draws every chart. (The fit's and the tune's pages are
checked in tests/study/test_fit.py and test_tune*.py, on the runs those tests make anyway.)"""
from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from page_tables import PageTables, draw_under_node, read_page, self_contained
from vsj_cosim.cli import main
from vsj_cosim.units import format_value

N = 6
TRACKING = "stiffness tracking |K - K_e|/K_e"


@pytest.fixture(scope="module")
def mc(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("mc")
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", str(N), "--seed", "5", "--stop-time", "0.2",
                 "--jobs", "1", "-q", "--out", str(out)]) == 0
    return out


def samples(out: Path) -> list[dict]:
    with open(out / "samples.csv", newline="") as f:
        return list(csv.DictReader(f))


def column(rows: list[dict], quantity: str) -> np.ndarray:
    key = next(k for k in rows[0] if k.startswith(f"{TRACKING}.{quantity}"))
    return np.array([float(r[key]) for r in rows])


def test_statistics_are_samples_csvs_judged_against_the_stated_bound(mc):
    text = (mc / "report.html").read_text()
    page = read_page(mc / "report.html")
    assert self_contained(text, page)
    rows = samples(mc)
    stats = page.table("stats")
    head = stats.head()
    by_quantity = {r[1].text: r for r in stats.body()}
    assert list(by_quantity) == ["mean", "rms", "max"]
    folders = [href.rstrip("/") for _t, key, href in page.links if key == "href"]
    assert len(folders) == N and all((mc / f).is_dir() for f in folders)
    (tracking,) = [m for m in json.loads((mc / folders[0] / "metrics.json").read_text())["metrics"]
                   if m["name"] == TRACKING]
    bound = tracking["bound"]["mean"]  # the scenario's own bound on the mean: <= bound
    for quantity, row in by_quantity.items():
        x = column(rows, quantity)
        cells = dict(zip(head, row))
        expected = {"mean": np.mean(x), "std": np.std(x, ddof=1), "p05": np.percentile(x, 5),
                    "p50": np.percentile(x, 50), "p95": np.percentile(x, 95)}
        for key, value in expected.items():
            # the page shows format_value's 3 significant digits of the same double
            assert cells[key].text == format_value(float(value), "1"), (quantity, key)
        if quantity == "mean":
            for key in ("mean", "p05", "p50", "p95"):
                verdict = "pass" if expected[key] <= bound else "fail"
                assert verdict in cells[key].attrs["class"].split(), (key, expected[key], bound)
            passed = sum(json.loads((mc / f / "metrics.json").read_text())["metrics"][0]["pass"]["mean"]
                         for f in folders)
            assert cells["within"].text == f"{passed} of {N}"
        else:
            assert cells["bound"].text == "" and "pass" not in cells["mean"].attrs["class"]


def test_histograms_hold_every_sample_and_the_samples_table_sorts_by_value(mc):
    page = read_page(mc / "report.html")
    rows = samples(mc)
    charts = page.charts()
    assert [c["title"] for c in charts] == [f"{TRACKING}.{q}: {N} samples" for q in ("mean", "rms", "max")]
    for chart, quantity in zip(charts, ("mean", "rms", "max")):
        x = 100.0 * column(rows, quantity)  # in %, as the table prints it
        counts, edges = np.histogram(x, bins=min(30, max(5, N // 3)))
        steps = chart["series"][0]
        assert steps["y"][1:-1:2] == [float(c) for c in counts] and sum(steps["y"][1:-1:2]) == N
        np.testing.assert_allclose(steps["t"][1::2], edges, rtol=1e-9)
        mean = next(s for s in chart["series"] if s["name"] == "mean")
        assert mean["t"][0] == pytest.approx(np.mean(x), rel=1e-12)
    table = page.table("samples")
    body = table.body()
    assert [r[0].text for r in body] == [f"sample_{i + 1}" for i in range(N)]
    j = table.head().index("plant.clamp.f")  # a sampled value: its exact double for sorting, as samples.csv's
    key = next(k for k in rows[0] if k.split(" [")[0] == "plant.clamp.f")
    assert [float(r[j].attrs["data-v"]) for r in body] == [float(r[key]) for r in rows]
    out = draw_under_node(page)
    if out is not None:
        assert "error" not in out, out.get("error")
        assert [len(c["paths"]) for c in out["charts"]] == [len(c["series"]) for c in charts]


def test_no_plot_leaves_the_page_out(tmp_path):
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", "2", "--stop-time", "0.05", "--jobs", "1", "-q",
                 "--no-plot", "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "report.html").exists() and (tmp_path / "montecarlo.json").is_file()


def test_show_names_the_monte_carlo_page_where_there_is_no_display(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", "2", "--stop-time", "0.05", "--jobs", "1", "-q",
                 "--show", "--out", str(tmp_path)]) == 0
    assert f"the page is {(tmp_path / 'report.html').resolve()}" in capsys.readouterr().err
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", "2", "--show", "--no-plot"]) == 2
    assert "--show opens report.html, which --no-plot leaves out" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node to run the page's script")
def test_the_convergence_chart_ticks_whole_evaluations_and_decades():
    """Three evaluations: whole ticks 1, 2, 3 (not 1.2, 1.4, ...); objectives over two decades (more than the
    factor 20 at which convergence.png turns logarithmic too): the y ticks are the decades 0.01, 0.1, 1."""
    from vsj_cosim.output.report_html import document
    from vsj_cosim.output.report_pages import convergence_chart

    history = [{"eval": k + 1, "objective": v, "feasible": True} for k, v in enumerate([1.0, 0.01, 0.5])]
    chart = convergence_chart(history, percent=False)
    assert chart["ylog"] and chart["series"][1]["y"] == [1.0, 0.01, 0.01]  # the best so far
    page = PageTables(document("t", '<div id="charts"></div>', [chart]))
    out = draw_under_node(page)
    assert "error" not in out, out.get("error")
    texts = out["charts"][0]["texts"]
    assert texts[:3] == ["1", "2", "3"] and texts[3:6] == ["0.01", "0.1", "1"], texts


def test_a_search_whose_every_evaluation_failed_still_gets_a_page_that_draws():
    from vsj_cosim.output.report_pages import tune_page

    nan = float("nan")
    row = {"eval": 1, "params": {"lag.tau": 1.5}, "objective": nan, "score": nan, "feasible": False,
           "violation": 0.0, "terms": {}, "constraints": {}, "seconds": 0.1, "warnings": 0,
           "error": "instance 'lag': fmi2DoStep returned fmi2Error at t = 0 s"}
    info = {"command": "vsj-cosim tune lag.toml", "method": "local", "seed": 0, "max_evals": 1, "penalty": 10.0,
            "objective_scale": 1.0, "combine": "sum", "scenarios": ["lag.toml"],
            "parameters": [{"name": "lag.tau", "lo": 0.01, "hi": 10.0, "log": True}],
            "terms": [{"weight": 1.0, "metric": "end.relative_error"}], "constraints": [], "evaluations_run": 1,
            "stopped": "budget", "wall_time_s": 0.1, "start": row, "best": row, "best_feasible": False,
            "history": [row]}
    page = PageTables(tune_page(info, percent=True))
    assert "fmi2DoStep returned fmi2Error" in page.table("history").body()[0][-1].text
    out = draw_under_node(page)
    assert out is None or "error" not in out, out
