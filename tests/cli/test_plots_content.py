"""What the figures of a run show (their axes, titles, labels and drawn data, not pixels): the tracking error over
time equals |K - K_e| / K_e of results.csv; the drive's saturation is shaded where plant.drive_saturated is true;
Fig. 22a draws the delivered torque beside the command; titles say "As the paper's Fig. ..."; Fig. 16 is one
panel per stiffness; an FMU run alone plots its outputs."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from vsj_cosim.cli import main
from vsj_cosim.output import plots


@pytest.fixture
def figures(monkeypatch):
    """file name -> the matplotlib figure plots would write (written too, and closed afterwards)."""
    import matplotlib.pyplot as plt
    kept: dict[str, object] = {}
    real_write, real_constrained = plots._write, plots._write_constrained
    close = plt.close
    monkeypatch.setitem(plt.rcParams, "figure.max_open_warning", 0)  # a sweep's figures, all kept open here
    monkeypatch.setattr(plots.plt, "close", lambda fig=None: None)  # kept open for inspection
    monkeypatch.setattr(plots, "_write", lambda fig, ax, path: kept.update({path.name: fig}) or real_write(fig, ax, path))
    monkeypatch.setattr(plots, "_write_constrained",
                        lambda fig, path: kept.update({path.name: fig}) or real_constrained(fig, path))
    yield kept
    for fig in kept.values():
        close(fig)


def columns(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.reader(path.open()))
    data = np.array(rows[1:], dtype=object)
    out = {}
    for j, head in enumerate(rows[0]):
        col = data[:, j]
        out[head.split(" [")[0]] = np.array([{"true": 1.0, "false": 0.0}.get(v, v) for v in col], dtype=float)
    return out


def one(figs: dict, prefix: str):
    (name,) = [n for n in figs if n.startswith(prefix)]
    return figs[name]


def test_the_tracking_error_over_time_is_the_metrics_quantity(tmp_path, figures):
    assert main(["run", "rated_sine", "--stop-time", "0.3", "-q", "--out", str(tmp_path)]) == 0
    col = columns(tmp_path / "results.csv")
    fig = one(figures, "plot6_tracking_error_over_time")
    (ax,) = fig.axes
    assert ax.get_title().startswith("Tracking error over time") and ax.get_ylabel() == "relative tracking error [%]"
    (line,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("stiffness tracking")]
    # 301 rows: below the decimation threshold, so every sample is drawn; the same arithmetic as the metric
    np.testing.assert_array_equal(line.get_xdata(), col["time"])
    np.testing.assert_allclose(line.get_ydata(), 100 * np.abs(col["plant.K"] - col["kref.y"]) / np.abs(col["kref.y"]),
                               rtol=1e-12)


def test_fig22a_draws_the_delivered_torque_and_marks_the_drive_saturation(tmp_path, figures):
    assert main(["run", "rated_sine", "--stop-time", "0.3", "-q", "--out", str(tmp_path)]) == 0
    col = columns(tmp_path / "results.csv")
    saturated = col["plant.drive_saturated"] > 0.5
    assert saturated.any() and not saturated.all()  # rated_sine's start saturates the drive (the case shown)
    ax = one(figures, "fig22a").axes[0]
    assert ax.get_title().startswith("As the paper's Fig. 22a: ") and "(paper)" not in ax.get_title()
    lines = {ln.get_label().split(" (")[0]: ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(lines["delivered torque tau_Rm"].get_ydata(), col["plant.tau_Rm"])
    np.testing.assert_array_equal(lines["commanded torque T_R"].get_ydata(), col["controller.tau_R"])
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    share = 100 * saturated.mean()
    assert f"plant.drive_saturated true ({share:.3g} % of the drawn samples)" in legend
    (shade,) = [c for c in ax.collections if c.get_label().startswith("plant.drive_saturated")]
    # the shaded polygon spans from the first saturated sample to the sample after the last one (held)
    xs = shade.get_paths()[0].vertices[:, 0]
    first, last = np.flatnonzero(saturated)[[0, -1]]
    assert xs.min() <= col["time"][first] and col["time"][min(last + 1, len(saturated) - 1)] <= xs.max()
    for name in figures:  # every figure of the run marks it
        if not name.startswith("plot6"):
            assert any(c.get_label().startswith("plant.drive_saturated") for c in figures[name].axes[0].collections), name


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_fig16_is_one_panel_per_stiffness(tmp_path, figures):
    assert main(["run", "paper_open_loop", "--stop-time", "0.05", "-q", "--jobs", "1", "--out", str(tmp_path)]) == 0
    fig = one(figures, "fig16")
    visible = [ax for ax in fig.axes if ax.get_visible()]
    import json
    labels = [c["label"] for c in json.loads((tmp_path / "summary.json").read_text())["combinations"]]
    assert len(visible) == len(labels) == 4
    assert [ax.get_title() for ax in visible] == labels
    assert len({ax.get_ylim() for ax in visible}) == 1  # shared y: the amplitudes compare at a glance
    assert fig._suptitle.get_text().startswith("As the paper's Fig. 16: ")
    assert one(figures, "fig14").axes[0].get_title().startswith("As the paper's Fig. 14: ")  # still overlaid
    assert len(one(figures, "fig14").axes[0].get_lines()) == 4


def test_an_fmu_run_alone_plots_its_outputs(tmp_path, figures, monkeypatch):
    from fmus_src.testfmus import build_test_fmu
    lag1 = build_test_fmu("Lag1", tmp_path / "fmu")
    monkeypatch.chdir(tmp_path)
    # --no-isolate: the figures are inspected in this process (a third-party FMU's run is otherwise forked)
    assert main(["run", str(lag1), "--step", "0.01", "-q", "--no-isolate"]) == 0
    outputs = ["y", "above", "steps"]  # Lag1's outputs (tests/fmus_src/Lag1/modelDescription.xml)
    fig = one(figures, "plot1_outputs_of_lag1_fmu")
    assert [ax.get_title(loc="left") for ax in fig.axes] == [f"Lag1.{v}" for v in outputs]
    assert (tmp_path / "results" / "Lag1" / "plot1_outputs_of_lag1_fmu.png").is_file()
    y = columns(tmp_path / "results" / "Lag1" / "results.csv")["Lag1.y"]
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), y)
    assert [ax.get_ylabel() for ax in fig.axes] == ["[1]"] * 3  # Lag1 declares no units; not one taken from another
