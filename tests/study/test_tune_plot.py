"""convergence.png as the user reads it: evaluations on integer ticks, and a fractional objective in %, as the run's
metrics table prints it (the figure is inspected before it is written, not its pixels)."""
from __future__ import annotations

from types import SimpleNamespace as NS

import pytest

from vsj_cosim.study import tune_output


@pytest.fixture
def drawn(monkeypatch):
    figs = []
    monkeypatch.setattr(tune_output, "write_png", lambda fig, path: figs.append(fig))
    yield figs
    import matplotlib.pyplot as plt
    for fig in figs:
        plt.close(fig)


def outcome(objectives: list[float]):
    return NS(history=[NS(objective=o, feasible=True, cases={}) for o in objectives])


@pytest.mark.parametrize("percent, scale, label", [(True, 100.0, "objective [%]"), (False, 1.0, "objective")])
def test_convergence_has_integer_ticks_and_percent_for_a_fraction(drawn, tmp_path, percent, scale, label):
    objectives = [0.05, 0.02, 0.03, 0.011, 0.0105]  # 5 evaluations: matplotlib's default would tick 0.5, 1.0, ...
    tune_output.plot_convergence(outcome(objectives), "t", tmp_path / "c.png", percent=percent)
    ax = drawn[0].axes[0]
    assert ax.get_ylabel() == label
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks
    points = next(ln for ln in ax.get_lines() if ln.get_label() == "evaluation (feasible)")
    assert list(points.get_ydata()) == [scale * o for o in objectives]
    best = next(ln for ln in ax.get_lines() if ln.get_label() == "best feasible so far")
    assert list(best.get_ydata()) == [scale * o for o in (0.05, 0.02, 0.02, 0.011, 0.0105)]


def test_which_objectives_are_fractions():
    def problem(*terms):
        metrics = [NS(kind="tracking"), NS(kind="step"), NS(kind="value_at")]
        return NS(scenarios=[NS(study=NS(metrics=metrics))],
                  terms=[NS(ref=NS(scenario=0, index=i, quantity=q)) for i, q in terms])
    assert tune_output.objective_is_fraction(problem((0, "mean"), (1, "overshoot")))
    assert not tune_output.objective_is_fraction(problem((0, "mean"), (1, "rise_time")))  # seconds in the sum
    assert not tune_output.objective_is_fraction(problem((2, "value")))


def test_the_tune_report_gives_a_fractional_objective_in_percent_too(capsys):
    from vsj_cosim.cli.commands.tune import _report
    out = NS(history=[NS(objective=0.0125, feasible=True, params={}, terms={}, constraints={}, cases={}),
                      NS(objective=0.005, feasible=True, params={}, terms={}, constraints={}, cases={})],
             start=0, best=1, feasible=True, stopped="max evaluations")
    out.best_evaluation = out.history[1]
    _report(out, 1.0, tune_output.Path("x"), [], fraction=True)
    text = capsys.readouterr().out
    assert "start (eval 1): objective 0.0125 (1.25 %)" in text and "best (eval 2): objective 0.005 (0.5 %)" in text
    _report(out, 1.0, tune_output.Path("x"), [], fraction=False)
    assert "%" not in capsys.readouterr().out.replace("eval/s", "")
