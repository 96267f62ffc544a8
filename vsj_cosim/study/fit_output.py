"""What `vsj-cosim fit` writes into its output folder:

- fit.json: the estimates (value, standard error, 95 % interval, in the parameters' own units), their
  correlation matrix, the residual RMS per matched column (in its unit) and weighted, the evaluations, the
  warnings, the set-up (command, data file, matches and their noise scales, bounds);
- <name>_fitted.toml: the scenario file as given (with the command's --set overrides), the estimates written
  in (repr: the very floats that were simulated) and a note saying how they were found. It is the scenario
  itself (its connections as written), not the run with --drive's recorded inputs;
- fit.png: per matched column, the recording and the fitted simulation, and below it the residuals;
- report.html: all of it on one offline page (output.report_pages): the estimates, correlations and
  identifiability warnings, and fit.png's curves as zoomable charts.
"""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from ..output.atomic import write_png, write_text
from ..output.report_pages import fit_page, time_chart
from ..system.scenario import Scenario
from .fit import FitProblem, FitResult
from .found_output import scenario_with_values, write_json


def column_rms(problem: FitProblem, result: FitResult) -> dict[str, float]:
    """Unweighted RMS of (simulation - recording) per matched column, in the column's unit."""
    n = problem.recording.time.size
    out = {}
    for j, m in enumerate(problem.matches):
        part = result.residuals[j * n:(j + 1) * n] * m.sigma
        out[m.column] = float(math.sqrt(float(part @ part) / n))
    return out


def fit_dict(problem: FitProblem, result: FitResult, command: str, notes: list[str]) -> dict:
    keys = [p.key for p in result.params]
    return {
        "command": command,
        "data": str(problem.recording.path),
        "estimates": {p.key: {"value": v, "stderr": s, "ci95": list(ci), "start": x0, "lo": p.lo, "hi": p.hi,
                              "log": p.log}
                      for p, v, s, ci, x0 in zip(result.params, result.values, result.stderr, result.ci95,
                                                 result.start)},
        "correlation": {"parameters": keys, "matrix": [[float(v) for v in row] for row in result.correlation]},
        "residual_rms": column_rms(problem, result),
        "weighted_residual_rms": math.sqrt(2.0 * result.cost / result.residuals.size),
        "residual_variance": result.residual_variance,
        "matches": [{"variable": m.key, "column": m.column, "noise_scale": m.sigma, "noise_scale_from": m.sigma_source}
                    for m in problem.matches],
        "samples": int(problem.recording.time.size),
        "residuals": int(result.residuals.size),
        "degrees_of_freedom": result.dof,
        "cost_start": result.start_cost,
        "cost": result.cost,
        "singular_values": result.singular_values,
        "evaluations": result.evaluations,
        "failed_evaluations": result.failed,
        "jacobians": result.jacobians,
        "optimizer": result.message,
        "wall_time_s": result.wall_time,
        "warnings": result.warnings,
        "notes": notes,
    }


def fitted_scenario_text(sc: Scenario, values: dict[str, float], overrides: list[str], note: str) -> tuple[str, str]:
    """(file name, TOML text) of the scenario with the estimates written in."""
    return scenario_with_values(sc, values, overrides, f"{sc.name}_fitted", "[parameters fitted by vsj-cosim fit]",
                                f"# Fitted from {sc.path.name} by vsj-cosim fit (see the last note).\n", note)


def describe(problem: FitProblem, result: FitResult, command: str) -> str:
    parts = ", ".join(f"{p.key} = {v:.6g} +- {s:.2g}" for p, v, s in zip(result.params, result.values, result.stderr))
    return (f"Parameters fitted to {problem.recording.path.name} with `{command}`: {parts} (standard errors); "
            f"weighted residual RMS {math.sqrt(2.0 * result.cost / result.residuals.size):.4g}.")


def plot_fit(problem: FitProblem, result: FitResult, path: Path, title: str) -> None:
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    t = problem.recording.time
    n = t.size
    k = len(problem.matches)
    fig, axes = plt.subplots(2 * k, 1, figsize=(8, 3.2 * k + 0.6), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1.3] * k}, squeeze=False)
    for j, m in enumerate(problem.matches):
        data = problem.recording.columns[m.column]
        err = result.residuals[j * n:(j + 1) * n] * m.sigma
        unit = problem.scenario.system.unit(m.key)
        ax, axr = axes[2 * j, 0], axes[2 * j + 1, 0]
        ax.plot(t, data, ".", ms=2, color="tab:gray", label=f"recording: {m.column}")
        ax.plot(t, data + err, "-", lw=1.2, color="tab:blue", label=f"fit: {m.key}")
        ax.set_ylabel(f"{m.key}" + (f" [{unit}]" if unit else ""), fontsize=8)
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        axr.plot(t, err, ".", ms=2, color="tab:red")
        axr.axhline(0.0, color="k", lw=0.6)
        for s in (-2.0, 2.0):
            axr.axhline(s * m.sigma, color="tab:gray", lw=0.6, ls="--")
        axr.set_ylabel("residual" + (f" [{unit}]" if unit else ""), fontsize=8)
        axr.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title("\n".join(textwrap.wrap(title, 90)[:3]), fontsize=9)
    fig.tight_layout()
    write_png(fig, path)


def write_all(out: Path, problem: FitProblem, result: FitResult, original: Scenario, command: str,
              overrides: list[str], notes: list[str]) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    info = fit_dict(problem, result, command, notes)
    write_json(out / "fit.json", info)
    name, text = fitted_scenario_text(original, result.as_dict(), overrides, describe(problem, result, command))
    write_text(out / name, text)
    estimates = ", ".join(f"{p.key} = {v:.4g}" for p, v in zip(result.params, result.values))
    plot_fit(problem, result, out / "fit.png", f"vsj-cosim fit {original.name}: {estimates} "
             f"(dashed: +-2 noise scales)")
    units = {p.key: problem.scenario.system.unit(p.key) for p in result.params}
    write_text(out / "report.html", fit_page(info, units, fit_charts(problem, result)))
    return ["fit.json", name, "fit.png", "report.html"]


def fit_charts(problem: FitProblem, result: FitResult) -> list[dict]:
    """The page's charts of fit.png: per matched column the recording and the fit, then the residuals."""
    t = problem.recording.time
    n = t.size
    charts = []
    for j, m in enumerate(problem.matches):
        data = problem.recording.columns[m.column]
        err = result.residuals[j * n:(j + 1) * n] * m.sigma
        unit = problem.scenario.system.unit(m.key)
        label = f"{m.key} [{unit}]" if unit else m.key
        charts.append(time_chart(f"{m.key}: the recording and the fit", label, t,
                                 [(f"recording: {m.column}", data, "points"), (f"fit: {m.key}", data + err, "line")]))
        band = np.full(n, 2.0 * m.sigma)
        charts.append(time_chart(f"{m.key}: residual (simulation - recording)", f"residual [{unit or '1'}]", t,
                                 [("residual", err, "points"), ("+2 noise scales", band, "line"),
                                  ("-2 noise scales", -band, "line")]))
    return charts
