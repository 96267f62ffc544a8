"""report.html in a real headless browser (Debian's chromium through selenium and Debian's chromedriver; .ci/run
installs both where it can): the page of a run and of a sweep loads from file:// without a network, with no
console error, draws its charts as SVG, zooms, and its screenshot is not blank; so do the summary pages of a
Monte Carlo run (whose samples table sorts on a click), a fit and a tune. Skipped, with the reason, where
the browser or its driver is missing (as the ECOS tests are without libtbb)."""
from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from conftest import ROOT
from vsj_cosim.cli import main

CHROMIUM, DRIVER = shutil.which("chromium") or shutil.which("chromium-browser"), shutil.which("chromedriver")
webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is in the [test] extra")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER),
                                reason="no chromium / chromedriver (apt-get install chromium chromium-driver)")


@pytest.fixture(scope="module")
def browser():
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,900",
                "--disable-background-networking", "--no-first-run"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    yield driver
    driver.quit()


def _colours(png: bytes) -> int:
    """Distinct colours of a screenshot (matplotlib reads PNGs): a blank page has one or two."""
    import io

    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(io.BytesIO(png), format="png")
    return len(np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0))


def _check_page(driver, page: Path, min_charts: int) -> None:
    driver.get(page.resolve().as_uri())
    time.sleep(0.5)  # the charts are drawn on load
    severe = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    assert not severe, severe
    svgs = driver.find_elements("css selector", "svg")
    drawn = driver.find_elements("css selector", "svg path, svg polyline")
    assert len(svgs) >= min_charts and len(drawn) >= min_charts, (len(svgs), len(drawn))
    assert _colours(driver.get_screenshot_as_png()) > 20


def test_a_runs_report_loads_draws_and_zooms(browser, tmp_path):
    out = tmp_path / "run"
    assert main(["run", "paper_sine", "--stop-time", "0.3", "-q", "--out", str(out)]) == 0
    _check_page(browser, out / "report.html", min_charts=5)
    svg = browser.find_elements("css selector", "svg")[0]
    before = svg.get_attribute("innerHTML")
    browser.execute_script(  # the wheel over a chart's middle zooms it in
        "const s = arguments[0], r = s.getBoundingClientRect();"
        "s.dispatchEvent(new WheelEvent('wheel', {deltaY: -300, clientX: r.left + r.width / 2,"
        " clientY: r.top + r.height / 2, bubbles: true, cancelable: true}));", svg)
    time.sleep(0.3)
    assert not [e for e in browser.get_log("browser") if e.get("level") == "SEVERE"]
    assert svg.get_attribute("innerHTML") != before, "the chart did not redraw on the wheel"


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_a_sweeps_report_loads_and_links_its_combinations(browser, tmp_path):
    out = tmp_path / "sweep"
    assert main(["run", str(ROOT / "scenarios" / "paper_open_loop.toml"), "--stop-time", "0.2", "-q",
                 "--out", str(out)]) == 0
    _check_page(browser, out / "report.html", min_charts=1)
    links = [a.get_attribute("href") for a in browser.find_elements("css selector", "a")]
    assert any(h and h.endswith("report.html") for h in links), links
    combination = next(h for h in links if h and h.endswith("report.html"))
    browser.get(combination)
    time.sleep(0.3)
    assert not [e for e in browser.get_log("browser") if e.get("level") == "SEVERE"]


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_a_monte_carlo_runs_report_loads_draws_and_sorts_its_samples(browser, tmp_path):
    out = tmp_path / "mc"
    assert main(["run", "rated_sine_uncertain", "--monte-carlo", "4", "--stop-time", "0.1", "--jobs", "1", "-q",
                 "--out", str(out)]) == 0
    _check_page(browser, out / "report.html", min_charts=3)  # a histogram per tracking quantity
    heads = browser.find_elements("css selector", "table.samples th")
    column = [h.text for h in heads].index("plant.clamp.f")
    heads[column].click()  # sorted by the sampled value, ascending
    time.sleep(0.2)
    values = [float(c.get_attribute("data-v")) for c in
              browser.find_elements("css selector", f"table.samples tbody td:nth-child({column + 1})")]
    assert len(values) == 4 and values == sorted(values)
    heads[column].click()  # and the other way round
    time.sleep(0.2)
    again = [float(c.get_attribute("data-v")) for c in
             browser.find_elements("css selector", f"table.samples tbody td:nth-child({column + 1})")]
    assert again == sorted(values, reverse=True)
    assert not [e for e in browser.get_log("browser") if e.get("level") == "SEVERE"]


LAG = """
name = "lag_page"
record = ["lag.y"]
[experiment]
stop_time = 0.5
step = 0.01
[instances.lag]
fmu = "{fmu}"
parameters = {{ u = 2.0, tau = 0.3 }}
[[metrics]]
kind = "final_value"
name = "end"
signal = "lag.y"
target = 1.5
"""


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_a_fits_and_a_tunes_reports_load_and_draw(browser, tmp_path, lag_fmu):
    import numpy as np

    sc = tmp_path / "lag.toml"
    sc.write_text(LAG.format(fmu=lag_fmu))
    t = np.arange(51) * 0.01  # Lag's exact steps for tau = 0.1 with u = 2 held, with seeded noise
    y = 2.0 * (1.0 - np.exp(-t / 0.1)) + np.random.default_rng(2).normal(0.0, 0.01, t.size)
    rows = "".join(f"{a!r},{b!r}\n" for a, b in zip(t.tolist(), y.tolist()))
    (tmp_path / "rec.csv").write_text("time,y_meas\n" + rows)
    assert main(["fit", str(sc), "--data", str(tmp_path / "rec.csv"), "--estimate", "lag.tau=0.01:10:log",
                 "--match", "lag.y=y_meas", "--noise", "y_meas=0.01", "--out", str(tmp_path / "fit"), "-q"]) == 0
    _check_page(browser, tmp_path / "fit" / "report.html", min_charts=2)  # the fit and its residuals
    assert main(["tune", str(sc), "--vary", "lag.tau=0.01:10:log", "--objective", "end.relative_error",
                 "--max-evals", "12", "--out", str(tmp_path / "tune")]) in (0, 1)
    _check_page(browser, tmp_path / "tune" / "report.html", min_charts=1)  # the convergence chart
    ticks = [el.text for el in browser.find_elements("css selector", "svg text")]
    numbers = [float(s) for s in ticks if s.replace(".", "", 1).isdigit()]
    assert numbers and all(v == int(v) for v in numbers[:3]), ticks  # the evaluation axis: whole numbers
