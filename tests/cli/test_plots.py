"""Plots as a user reads them: file names cut at word boundaries and safe, one legend entry for a curve all
combinations share, the combination named in its own plots, and the normalised / ramp-free curves."""
from __future__ import annotations

import numpy as np
import pytest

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
    monkeypatch.setattr(plots, "write_png", lambda fig, path: figures.append(fig))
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
])
def test_plot_keys_are_checked(tmp_path, capsys, extra, message):
    from vsj_cosim.cli import main
    f = tmp_path / "p.toml"
    f.write_text('[experiment]\nstop_time = 0.01\nstep = 0.001\n[instances.plant]\nfmu = "VSJPlant"\n'
                 f'[[plots]]\ntitle = "w"\nseries = ["plant.w_2"]\n{extra}\n')
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(f) in err
