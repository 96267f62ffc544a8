"""report.html: self-contained (nothing fetched: no src/href, no URL but the SVG namespace), the metrics table
with pass/fail against the stated bound (checked against metrics.json), the notes, and the chart data equal to
results.csv (every sample of a short run; every extreme of a long one); its script runs under node with a
minimal DOM (tests/output/dom_shim.js) and draws every chart, also after zoom, pan and reset. A real browser's
test is a later issue."""
from __future__ import annotations

import csv
import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from vsj_cosim.cli import main
from vsj_cosim.output.report_html import HTML_BUCKETS, bound_verdict


class Page(HTMLParser):
    def __init__(self, text: str):
        super().__init__()
        self.links: list[tuple[str, str, str]] = []
        self.rows: list[list[str]] = []
        self.classes: list[str] = []
        self.notes: list[str] = []
        self.scripts: dict[str, str] = {}
        self._cell: list[str] | None = None
        self._where: list[str] = []
        self._script: str | None = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if key in a:
                self.links.append((tag, key, a[key]))
        self._where.append(a.get("class", "") if tag in ("table", "ul") else self._where[-1] if self._where else "")
        if tag == "tr" and self._where[-1] == "metrics":
            self.rows.append([])
            self.classes.append(a.get("class", ""))
        if tag == "td" and self._where[-1] == "metrics":
            self._cell = []
        if tag == "script":
            self._script = a.get("id", "code")
            self.scripts[self._script] = ""

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.rows[-1].append("".join(self._cell))
            self._cell = None
        if tag == "script":
            self._script = None
        if self._where:
            self._where.pop()

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._script is not None:
            self.scripts[self._script] += data
        if self._where and self._where[-1] == "notes" and data.strip():
            self.notes.append(data)


def columns(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.reader(path.open()))
    conv = {"true": 1.0, "false": 0.0}
    return {h.split(" [")[0]: np.array([float(conv.get(r[j], r[j])) for r in rows[1:]]) for j, h in enumerate(rows[0])}


@pytest.fixture(scope="module")
def rated(tmp_path_factory):
    out = tmp_path_factory.mktemp("rated")
    assert main(["run", "rated_sine", "--stop-time", "0.3", "-q", "--out", str(out)]) == 0
    return out


def test_the_page_is_self_contained_with_metrics_notes_and_every_sample(rated):
    text = (rated / "report.html").read_text()
    page = Page(text)
    assert page.links == []  # no stylesheet, script or image fetched from anywhere
    assert text.count("http") == text.count("http://www.w3.org/2000/svg")  # the SVG namespace name only
    data = json.loads((rated / "metrics.json").read_text())
    (tracking,) = [m for m in data["metrics"] if m["kind"] == "tracking"]
    row = next(r for r, c in zip(page.rows, page.classes) if r[1:2] == ["mean"])
    if "pass" in tracking:  # the scenario states a bound of its own: the verdict metrics.json gives
        expected = "pass" if tracking["pass"]["mean"] else "fail"
    else:  # only the paper's "< 5 %"
        expected = "pass" if tracking["values"]["mean"] < 0.05 else "fail"
        assert row[4] == "< 5 % (the paper's)"
    assert row[0] == tracking["name"] and row[3] == "< 5 %" and row[5] == expected
    assert [r[1] for r in page.rows if r and r[0] == tracking["name"]] == ["mean", "rms", "max"]
    for note in data["notes"]:
        assert note in page.notes
    charts = json.loads(page.scripts["chart-data"])
    col = columns(rated / "results.csv")
    titles = [c["title"] for c in charts]
    assert "As the paper's Fig. 19a: Real-time stiffness tracking (sine reference)" in titles
    assert "Tracking error over time" in titles
    recorded = [h for h in col if h != "time"]
    shown = {s["ref"] for c in charts for s in c["series"]} | {s["name"] for c in charts for s in c["shade"]}
    assert set(recorded) - shown <= {"controller.saturated"}, set(recorded) - shown  # every recorded signal
    # is on the page: as a curve, or as shading where a flag is true (controller.saturated never is here)
    assert not col["controller.saturated"].any()
    # rounded to DIGITS = 9 significant digits: within half a unit of the 9th, a relative 5e-9
    for c in charts:  # 301 rows: below the decimation, every sample
        np.testing.assert_allclose(c["t"], col["time"], rtol=5e-9, atol=0)
    fig19 = charts[titles.index("As the paper's Fig. 19a: Real-time stiffness tracking (sine reference)")]
    np.testing.assert_allclose(fig19["series"][0]["y"], col["plant.K"], rtol=5e-9)
    shade = fig19["shade"][0]
    assert shade["name"] == "plant.drive_saturated" and shade["on"] == [int(v) for v in col["plant.drive_saturated"]]


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_a_long_run_keeps_every_extreme(tmp_path):
    # 50 001 rows, more than the 4 x HTML_BUCKETS below which nothing is decimated
    assert main(["run", "paper_sine", "--stop-time", "0.5", "--step", "1e-5", "-q", "--out", str(tmp_path)]) == 0
    charts = json.loads(Page((tmp_path / "report.html").read_text()).scripts["chart-data"])
    col = columns(tmp_path / "results.csv")
    n = len(col["time"])
    assert n > 4 * HTML_BUCKETS
    chart = next(c for c in charts if c["title"].startswith("As the paper's Fig. 20a"))
    assert len(chart["t"]) < n
    y = np.array(chart["series"][0]["y"])
    # the envelope keeps each series' minimum and maximum of every slice, so the extremes of the run are there
    assert y.max() == pytest.approx(col["plant.psi"].max(), rel=5e-9)
    assert y.min() == pytest.approx(col["plant.psi"].min(), rel=5e-9, abs=1e-300)
    assert chart["t"][0] == col["time"][0] and chart["t"][-1] == pytest.approx(col["time"][-1], rel=1e-12)


@pytest.mark.parametrize("value, stated, verdict", [
    (0.0499, "< 5 %", "pass"), (0.05, "< 5 %", "fail"), (0.05, "<= 5 %", "pass"), (0.03, "> 0.02", "pass"),
    (0.0969, 0.103, ""),  # a bare number is the paper's published value: beside ours, not judged
    (float("nan"), "< 5 %", ""),
])
def test_bounds(value, stated, verdict):
    assert bound_verdict(value, stated)[0] == verdict


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node to run the page's script")
def test_the_script_draws_every_chart_and_survives_zoom_pan_and_reset(rated):
    page = Page((rated / "report.html").read_text())
    charts = json.loads(page.scripts["chart-data"])
    shim = Path(__file__).with_name("dom_shim.js")
    proc = subprocess.run(["node", str(shim)], input=json.dumps({"data": charts, "script": page.scripts["code"]}),
                          capture_output=True, text=True, timeout=60)
    out = json.loads(proc.stdout)
    assert "error" not in out, out.get("error")
    assert len(out["charts"]) == len(charts)
    for drawn, chart in zip(out["charts"], charts):
        assert len(drawn["paths"]) == len(chart["series"]) and all(d > 10 for d in drawn["paths"]), chart["title"]
    assert out["zoomed"]["paths"] and all(d > 10 for d in out["zoomed"]["paths"])
    assert out["reset"] == out["charts"][0]


def run_script(page: Page) -> dict:
    shim = Path(__file__).with_name("dom_shim.js")
    proc = subprocess.run(["node", str(shim)], input=json.dumps({"data": json.loads(page.scripts["chart-data"]),
                                                                "script": page.scripts["code"]}),
                          capture_output=True, text=True, timeout=60)
    return json.loads(proc.stdout)


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_a_sweep_gets_a_summary_page_linking_each_combination(tmp_path):
    assert main(["run", "paper_open_loop", "--stop-time", "0.05", "-q", "--jobs", "1", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "report.html").read_text()
    page = Page(text)
    summary = json.loads((tmp_path / "summary.json").read_text())
    links = [href for _tag, key, href in page.links if key == "href"]
    assert [link.split("/")[0] for link in links] == [c["folder"] for c in summary["combinations"]]
    assert all((tmp_path / link).is_file() for link in links)  # relative, offline: each combination's own page
    assert text.count("http") == text.count("http://www.w3.org/2000/svg")
    charts = json.loads(page.scripts["chart-data"])
    fig16 = next(c for c in charts if c["title"].startswith("As the paper's Fig. 16"))
    assert [s["name"] for s in fig16["series"]] == [c["label"] for c in summary["combinations"]]
    for series, combo in zip(fig16["series"], summary["combinations"]):
        col = columns(tmp_path / combo["folder"] / "results.csv")  # 51 rows: every sample
        np.testing.assert_allclose(series["y"], col["plant.tau_J"], rtol=5e-9, atol=1e-300)
    if shutil.which("node"):
        out = run_script(page)
        assert "error" not in out, out.get("error")
        assert [len(c["paths"]) for c in out["charts"]] == [len(c["series"]) for c in charts]


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node to run the page's script")
def test_a_run_that_failed_at_its_first_sample_still_gets_a_page_that_draws(tmp_path):
    from vsj_cosim.master.run import Result
    from vsj_cosim.output.report_html import page
    from vsj_cosim.resources import shipped_scenarios
    from vsj_cosim.system.scenario import load_scenario
    sc = load_scenario(shipped_scenarios() / "paper_sine.toml")
    one = Result(time=np.array([0.0]), values={ref: np.array([1.0]) for ref in sc.experiment.record},
                 units={}, status="error", error="instance 'plant': fmi2DoStep returned fmi2Error at t = 0 s")
    html_text = page(sc, one, [])
    assert "fmi2DoStep returned fmi2Error" in html_text and "no metrics" in html_text
    out = run_script(Page(html_text))
    assert "error" not in out, out.get("error")


def test_a_metrics_own_bound_comes_before_the_papers():
    from types import SimpleNamespace as NS

    from vsj_cosim.output.report_html import metric_rows
    m = NS(name="tracking", kind="tracking", values={"mean": 0.0106, "rms": 0.02, "max": 0.04},
           units={"mean": "1", "rms": "1", "max": "1"}, paper={"mean": "< 5 %"}, note="", bound={"mean": 0.01})
    rows = {r["quantity"]: r for r in metric_rows([m])}
    assert rows["mean"]["verdict"] == "fail" and rows["mean"]["bound"] == "<= 1 %"  # 1.06 % > 1 %, though < 5 %
    assert rows["rms"]["verdict"] == "" and rows["rms"]["bound"] == ""
    m.bound = {}
    assert metric_rows([m])[0]["verdict"] == "pass"  # only the paper's < 5 % left
