"""The histogram figure of one metric over the samples of a Monte Carlo run (`vsj-cosim run --monte-carlo`):
one panel per quantity, with the mean, the 5th and 95th percentiles and the bootstrap interval of the mean
marked. Fractions (unit "1") are drawn in %."""
from __future__ import annotations

import textwrap
from pathlib import Path

from .atomic import write_png


def plot_metric_histograms(title: str, quantities: list[tuple[str, list[float], str, dict]], path: Path) -> None:
    """quantities: (quantity, the finite values, unit, its statistics as in montecarlo.json)."""
    import matplotlib  # noqa: PLC0415 - only when plotting
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, len(quantities), figsize=(4.2 * len(quantities), 3.6), squeeze=False)
    for ax, (quantity, values, unit, stats) in zip(axes[0], quantities):
        scale, shown = (100.0, "%") if unit == "1" else (1.0, unit)
        ax.hist([scale * v for v in values], bins=min(30, max(5, len(values) // 3)), color="tab:blue", alpha=0.75)
        if stats.get("mean") is not None:
            ax.axvline(scale * stats["mean"], color="tab:red", label="mean")
            ax.axvspan(scale * stats["ci95"][0], scale * stats["ci95"][1], color="tab:red", alpha=0.15, zorder=0,
                       label="95 % interval of the mean")
            for key, style in (("p05", ":"), ("p95", "--")):
                ax.axvline(scale * stats[key], color="black", linestyle=style, label=key)
        ax.set_xlabel(f"{quantity} [{shown}]" if shown else quantity)
        ax.set_ylabel("samples")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("\n".join(textwrap.wrap(title, 100)[:2]), fontsize=9)
    fig.tight_layout()
    write_png(fig, path)
