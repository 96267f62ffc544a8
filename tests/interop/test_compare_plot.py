"""compare.png: a title, each variable above a panel of the differences engine - our master on the same grid,
y labels in the variables' SI units (the figure is inspected before it is written, not its pixels)."""
from __future__ import annotations

import numpy as np

from vsj_cosim.study import compare as cmp


def test_compare_plot_has_a_title_difference_panels_and_units(monkeypatch, tmp_path):
    figs = []
    monkeypatch.setattr(cmp, "write_png", lambda fig, path: figs.append(fig))
    t = np.linspace(0.0, 1.0, 101)
    ours = {"plant.K": 2000 + 1000 * np.sin(t), "plant.psi": 0.01 * t}
    offset = np.where(t > 0.5, 1e-9, 0.0)  # a difference the panel must show exactly
    engines = {"ecos (x)": (t, {"plant.K": ours["plant.K"] + offset, "plant.psi": ours["plant.psi"].copy()})}
    cmp.overlay_plot(t, ours, "vsj-cosim jacobi", engines, ["plant.K", "plant.psi"], tmp_path / "c.png",
                     units={"plant.K": "N.m/rad", "plant.psi": "rad"}, title="paper_sine: ecos against vsj-cosim")
    (fig,) = figs
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 4  # two variables, each with its difference panel
    assert fig._suptitle.get_text() == "paper_sine: ecos against vsj-cosim"
    by_label = {ax.get_ylabel(): ax for ax in visible}
    assert set(by_label) == {"[N.m/rad]", "difference [N.m/rad]", "[rad]", "difference [rad]"}
    (diff,) = [ln for ln in by_label["difference [N.m/rad]"].get_lines() if ln.get_label() == "ecos (x)"]
    # K + 1e-9 - K in floating point: within one ulp of 3000 (4.5e-13) of the offset
    np.testing.assert_allclose(diff.get_ydata(), offset, atol=1e-12, rtol=0)
    assert all(ax.get_xlabel() == "time [s]" for ax in fig.axes[-2:])
    import matplotlib.pyplot as plt
    plt.close(fig)
