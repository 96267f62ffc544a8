"""Plots as a user reads them: file names cut at word boundaries and safe, one legend entry for a curve all
combinations share, the combination named in its own plots, and the normalised / ramp-free curves."""
from __future__ import annotations

import numpy as np
import pytest

from scenario_files import scenario_text
from vsj_cosim.master.run import Result
from vsj_cosim.output import plots
from vsj_cosim.system.scenario import PlotSpec


def result(**values) -> Result:
    t = np.linspace(0.0, 1.0, 11)
    return Result(time=t, values={k: np.asarray(v(t) if callable(v) else v, float) for k, v in values.items()},
                  units={k: "rad" for k in values})


def test_file_names_are_cut_at_word_boundaries_and_safe():
    spec = PlotSpec(title="Stiffness adjustment motor torque during stiffness tracking (sine reference)",
                    series=["a.x"], figure="22a")
    name = plots.file_name(spec, 0)
    assert name == "fig22a_stiffness_adjustment_motor_torque_during_stiffness_tracking.png"
    words = "stiffness adjustment motor torque during stiffness tracking sine reference".split()
    assert all(part in words for part in name[len("fig22a_"):-4].split("_"))  # whole words only
    assert plots.file_name(PlotSpec(title="x" * 80, series=["a.x"]), 2) == "plot3_" + "x" * 60 + ".png"
    evil = PlotSpec(title="../t", series=["a.x"], figure="../../etc/passwd")
    assert plots.file_name(evil, 0) == "figetc_passwd_t.png"
    assert plots.file_names([evil, evil]) == ["figetc_passwd_t.png", "figetc_passwd_t_2.png"]


@pytest.fixture
def drawn(monkeypatch):
    """The figures plots would write, kept open for inspection instead of written."""
    figures = []
    monkeypatch.setattr(plots, "_write", lambda fig, ax, path: figures.append(fig))
    yield figures
    import matplotlib.pyplot as plt
    for fig in figures:
        plt.close(fig)


def test_sweep_overlay_has_one_entry_for_the_shared_reference(drawn, tmp_path):
    spec = PlotSpec(title="K", series=["plant.K", "kref.y"], labels=["K", "K_e"])
    runs = [(f"gain {g}", result(**{"plant.K": lambda t, g=g: g * t, "kref.y": lambda t: t})) for g in (1, 2, 3)]
    plots.plot_sweep(spec, runs, "s", tmp_path / "x.png")
    texts = [t.get_text() for t in drawn[0].axes[0].get_legend().get_texts()]
    assert texts == ["gain 1: K", "gain 2: K", "gain 3: K", "K_e (all combinations)"]


def test_a_combinations_plot_names_the_combination(drawn, tmp_path):
    spec = PlotSpec(title="speed", series=["p.w"], figure="15")
    plots.plot_run(spec, result(**{"p.w": lambda t: t}), "paper_open_loop", tmp_path / "x.png",
                   combination="K = 368 N.m/rad")
    assert drawn[0].axes[0].get_title().endswith("scenario paper_open_loop, combination K = 368 N.m/rad")


def test_normalised_and_ramp_free_curves():
    r = result(**{"p.theta": lambda t: 2.0 + 0.5 * np.minimum(t / 0.5, 1.0), "c.cmd": lambda t: 2.0 + 0.5 * (t > 0.3)})
    y, unit = plots._series(PlotSpec(title="n", series=["p.theta", "c.cmd"], normalize="c.cmd"), r, "p.theta")
    assert unit == "1" and y[0] == 0.0 and y[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(y, np.minimum(r.time / 0.5, 1.0), atol=1e-12)
    ramp = result(**{"p.phi": lambda t: 1.586 * t + 0.1 * np.exp(-t)})
    y, unit = plots._series(PlotSpec(title="r", series=["p.phi"], subtract_ramp=1.586), ramp, "p.phi")
    np.testing.assert_allclose(y, 0.1 * np.exp(-ramp.time), atol=1e-12)
    assert unit == "rad"


@pytest.mark.parametrize("extra, message", [
    ('normalize = "plant.K"', "plots[0].normalize: 'plant.K' must be one of the series"),
    ("subtract_ramp = nan", "plots[0].subtract_ramp: expected a finite number"),
    ('normalize = "plant.w_2"\nsubtract_ramp = 1.0', "not together with normalize"),
    ('subtract_ramp = "fast"', "plots[0].subtract_ramp: expected a number"),
    ('layout = "grid"', "plots[0].layout: expected one of overlay, panels, got 'grid'"),
])
def test_plot_keys_are_checked(tmp_path, capsys, extra, message):
    from vsj_cosim.cli import main
    f = tmp_path / "p.toml"
    f.write_text(scenario_text({"stop_time": 0.01, "step": 0.001}, {"plant": ("VSJPlant", {})})
                 + f'[[plots]]\ntitle = "w"\nseries = ["plant.w_2"]\n{extra}\n')
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(f) in err


def _draws(monkeypatch) -> list[bool]:
    """How each figure was drawn: False = the fixed margins, True = constrained layout."""
    calls: list[bool] = []
    real = plots._png
    monkeypatch.setattr(plots, "_png", lambda fig, ax, constrained: calls.append(constrained)
                        or real(fig, ax, constrained=constrained))
    return calls


def test_a_figure_whose_labels_fit_the_fixed_margins_is_drawn_once(monkeypatch, tmp_path):
    calls = _draws(monkeypatch)
    spec = PlotSpec(title="Stiffness adjustment motor torque during stiffness tracking (sine reference)",
                    series=["p.w"], figure="22a", ylabel="torque")
    plots.plot_run(spec, result(**{"p.w": lambda t: 3500.0 * t - 0.04}), "rated_sine", tmp_path / "x.png")
    assert calls == [False]
    assert (tmp_path / "x.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("how", ["wide tick labels", "long title"])
def test_labels_outside_the_fixed_margins_get_constrained_layout(monkeypatch, tmp_path, how):
    """A label the fixed margins would cut off is detected after the first draw and laid out again."""
    import matplotlib.pyplot as plt
    calls = _draws(monkeypatch)
    kept = []
    monkeypatch.setattr(plt, "close", lambda fig: kept.append(fig))
    if how == "wide tick labels":
        spec, values = PlotSpec(title="w", series=["p.w"]), lambda t: -555555.5 + 1111111.0 * t  # ticks like -400000
    else:  # the title's lines are counted, but one word longer than the figure is wide is not wrapped
        spec, values = PlotSpec(title="x" * 150, series=["p.w"]), lambda t: t
    plots.plot_run(spec, result(**{"p.w": values}), "s", tmp_path / "x.png")
    assert calls == [False, True]
    fig = kept[0]
    assert fig.get_layout_engine() is not None
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    label = ax.yaxis.label if how == "wide tick labels" else ax.title
    assert label.get_window_extent(renderer).x0 >= -0.5  # inside the figure now
