"""The summary pages (report.html) of a Monte Carlo run, a fit and a tune: the skeleton, style and chart script
of a run's page (output.report_html), offline and self-contained as it is. Each page is built from plain data --
what montecarlo.json, fit.json and history.json hold, and the arrays a chart shows -- so that this module, in the
output layer, needs nothing from study/ (which calls it)."""
from __future__ import annotations

import html
import math
from dataclasses import dataclass
from typing import Any, Sequence
from urllib.parse import quote

import numpy as np

from ..result import MetricResult
from ..system.scenario import Scenario
from ..units import format_value as fmt
from .report_html import BOUND_RE, chart_indices, document, json_samples, judge, summary_table

e = html.escape


def _num(value: Any) -> str:
    """A raw number for a sortable cell's data-v (its text may be formatted, "2.3 %")."""
    return repr(float(value)) if isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value) else ""


def time_chart(title: str, ylabel: str, t: Sequence[float], curves: list[tuple[str, Sequence[float], str]],
               xlabel: str = "time [s]") -> dict[str, Any]:
    """A chart over time of curves (name, values, "line" | "points"), decimated on their joint envelope as a
    run's chart is (every extreme of each slice kept)."""
    arrays = [np.asarray(y, dtype=float) for _n, y, _s in curves]
    idx = chart_indices(len(t), arrays)
    return {"title": title, "xlabel": xlabel, "ylabel": ylabel, "t": json_samples(np.asarray(t, dtype=float), idx),
            "series": [{"name": name, "ref": name, "style": style, "y": json_samples(y, idx)}
                       for (name, _y, style), y in zip(curves, arrays)], "shade": []}


def _vertical(name: str, x: float, top: float, dash: bool = True) -> dict[str, Any]:
    return {"name": name, "ref": name, "t": [x, x], "y": [0.0, top], "dash": dash}


def _bound_value(m: MetricResult, quantity: str) -> float | None:
    """The number a metric's bound on `quantity` sets (its own, else the paper's inequality), if any."""
    own = getattr(m, "bound", None) or {}
    if quantity in own:
        return float(own[quantity])
    stated = m.paper.get(quantity, "")
    match = BOUND_RE.match(stated) if isinstance(stated, str) else None
    try:
        return float(match.group(2)) / (100.0 if match.group(3) else 1.0) if match else None
    except ValueError:
        return None


def histogram_chart(label: str, values: list[float], unit: str, stats: dict, metric: MetricResult | None,
                    quantity: str) -> dict[str, Any]:
    """The histogram of one metric quantity as a step curve (the PNG's bins: min(30, max(5, n / 3))), with the
    mean, p05, p95 and the bound marked; fractions in %, as the terminal prints them."""
    scale, shown = (100.0, "%") if unit == "1" else (1.0, unit)
    x = scale * np.asarray(values, dtype=float)
    counts, edges = np.histogram(x, bins=min(30, max(5, len(x) // 3)))
    t = [float(edges[0])]
    y = [0.0]
    for k, c in enumerate(counts):
        t += [float(edges[k]), float(edges[k + 1])]
        y += [float(c), float(c)]
    t.append(float(edges[-1]))
    y.append(0.0)
    top = float(counts.max()) if counts.size else 1.0
    series = [{"name": "samples per bin", "ref": label, "t": t, "y": y}]
    if stats.get("mean") is not None:
        series.append(_vertical("mean", scale * stats["mean"], top, dash=False))
        series += [_vertical(k, scale * stats[k], top) for k in ("p05", "p95")]
    bound = _bound_value(metric, quantity) if metric is not None else None
    if bound is not None:
        series.append(_vertical(f"bound {fmt(bound, unit)}", scale * bound, top))
    return {"title": f"{label}: {len(values)} samples", "xlabel": f"{quantity} [{shown}]" if shown else quantity,
            "ylabel": "samples", "t": t, "series": series, "shade": []}


@dataclass
class SampleRows:
    """The samples of a Monte Carlo run as its page shows them, in sample order (samples.csv's rows)."""
    labels: list[str]
    status: list[str]                          # complete | failed | not run
    sampled: list[list[Any]]                   # per sample, the values of the uncertain keys (items by name)
    metrics: list[list[MetricResult] | None]
    errors: list[str]
    folders: list[str | None]                  # the sample's sub-folder, where kept


def _metric_of(samples: SampleRows, name: str) -> MetricResult | None:
    """A metric as one sample computed it: its units, the paper's values and its own bound (the same in all)."""
    return next((m for ms in samples.metrics for m in ms or [] if m.name == name), None)


def montecarlo_page(sc: Scenario, info: dict, columns: list[tuple[str, str]], units: dict,
                    table: dict[tuple[str, str], list[float | None]], samples: SampleRows,
                    overrides: list[str] | None = None) -> str:
    """The Monte Carlo page: the uncertainty set, the statistics of each metric quantity judged against its
    bound, the histograms, and a sortable table of the samples linking each one's folder."""
    n, failed = info["samples"], len(info["failed"])
    summary = summary_table((
        ("scenario", sc.name), ("description", sc.description), ("compare with the paper's", sc.study.paper),
        ("samples", f"{n} (seed {info['seed']}): {n - failed} complete, {failed} failed or not run"),
        ("status", info["status"]), ("overridden", "; ".join(overrides or [])),
        *((f"method: {k}", v) for k, v in info.get("method", {}).items())))
    keys = list(sc.study.uncertainty)
    uncertain = []
    for key in keys:
        spec = info["parameters"][key]
        params = ", ".join(f"{k} = {v}" for k, v in spec.items() if k not in ("dist", "note", "nominal", "drawn"))
        drawn = spec.get("drawn", {})
        if "counts" in drawn:
            got = ", ".join(f"{k}: {v}" for k, v in drawn["counts"].items())
        else:
            got = ", ".join(f"{k} {v:.6g}" for k, v in drawn.items() if isinstance(v, float))
        uncertain.append(f"<tr><td>{e(key)}</td><td>{e(spec.get('dist', ''))}</td><td>{e(params)}</td>"
                         f"<td>{e(str(spec.get('nominal', '')))}</td><td>{e(got)}</td>"
                         f"<td>{e(spec.get('note', '') or '')}</td></tr>")
    stat_rows, charts = [], []
    for name, q in columns:
        label = f"{name}.{q}"
        st, unit, metric = info["metrics"][label], units[(name, q)], _metric_of(samples, name)
        cells = []
        bound = ""
        for key in ("mean", "std", "p05", "p50", "p95"):
            value = st.get(key)
            verdict = ""
            if metric is not None and value is not None and key != "std":
                verdict, shown = judge(metric, q, value)
                bound = shown or bound
            cells.append(f'<td class="{verdict} num">{e(fmt(value, unit) if value is not None else "n/a")}</td>')
        lo, hi = st.get("ci95", [None, None])
        ci = f"[{fmt(lo, unit)}, {fmt(hi, unit)}]" if lo is not None else ""
        verdicts = [judge(m, q, m.values[q])[0] for ms in samples.metrics for m in ms or []
                    if m.name == name and q in m.values]
        within = f"{verdicts.count('pass')} of {len(verdicts)}" if bound else ""
        stat_rows.append(f"<tr><td>{e(name)}</td><td>{e(q)}</td>{''.join(cells)}<td>{e(ci)}</td>"
                         f"<td class='num'>{st['n']}</td><td>{e(bound)}</td><td>{e(within)}</td></tr>")
        values = [v for v in table[(name, q)] if v is not None and v == v]
        if values:
            charts.append(histogram_chart(label, values, unit, st, metric, q))
    head = ["sample", "status", *keys, *(f"{m}.{q}" for m, q in columns), "error"]
    rows = []
    for i, label in enumerate(samples.labels):
        folder = samples.folders[i]
        name = f'<a href="{e(quote(folder))}/">{e(label)}</a>' if folder else e(label)
        cells = [f'<td data-v="{i + 1}">{name}</td>', f"<td>{e(samples.status[i])}</td>"]
        cells += [f'<td class="num" data-v="{_num(v)}">{v:.6g}</td>' if _num(v) else f"<td>{e(str(v))}</td>"
                  for v in samples.sampled[i]]
        by = {m.name: m for m in samples.metrics[i] or []}
        for m_name, q in columns:
            value = table[(m_name, q)][i]
            verdict = judge(by[m_name], q, value)[0] if m_name in by and value is not None else ""
            text = fmt(value, units[(m_name, q)]) if value is not None else ""
            cells.append(f'<td class="{verdict} num" data-v="{_num(value)}">{e(text)}</td>')
        cells.append(f"<td>{e(samples.errors[i][:300])}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    notes = "".join(f"<li>{e(x)}</li>" for x in sc.study.notes)
    body = f"""<h1>{e(sc.name)}: Monte Carlo, {n} samples</h1>
{summary}
<h2>Uncertainty set</h2>
<table class="params uncertainty"><thead><tr><th>variable</th><th>distribution</th><th>parameters</th><th>nominal</th>
<th>drawn</th><th>note</th></tr></thead><tbody>{"".join(uncertain)}</tbody></table>
<h2>Metrics over the samples</h2>
<p class="hint">Statistics of the samples that ran to their end (montecarlo.json says how they are computed).
pass/fail of a statistic: against the scenario's own bound, else an inequality its paper values state, as on a
run's page; "within": the samples whose own value meets it.</p>
<table class="metrics stats"><thead><tr><th>metric</th><th>quantity</th><th>mean</th><th>std</th><th>p05</th>
<th>p50</th><th>p95</th><th>95 % interval of the mean</th><th>n</th><th>bound</th><th>within</th></tr></thead>
<tbody>{"".join(stat_rows) or '<tr><td colspan="11">no metrics</td></tr>'}</tbody></table>
<h2>Histograms</h2>
<p class="hint">Solid: the mean; dashed: p05, p95 and the bound. Wheel: zoom at the pointer; drag: pan; double
click: all.</p>
<div id="charts"></div>
<h2>Samples</h2>
<p class="hint">Click a column's head to sort by it. A sample's name opens its folder (results, metrics.json,
its resolved scenario); samples.csv has these rows in full precision.</p>
<div class="wide"><table class="sortable samples"><thead><tr>{"".join(f"<th>{e(h)}</th>" for h in head)}</tr>
</thead><tbody>{"".join(rows)}</tbody></table></div>
<h2>Notes</h2>
{"<ul class='notes'>" + notes + "</ul>" if notes else "<p>none</p>"}"""
    return document(f"{sc.name}: vsj-cosim Monte Carlo report", body, charts)


def _warnings(items: list[str]) -> str:
    return "<ul class='warnings'>" + "".join(f"<li class='warning'>{e(w)}</li>" for w in items) + "</ul>" \
        if items else "<p>none</p>"


def fit_page(info: dict, units: dict[str, str], charts: list[dict[str, Any]]) -> str:
    """A fit's page from fit.json's content: the estimates with their standard errors and intervals, the
    correlations, the identifiability warnings, the matched columns, and the charts the caller drew (the
    recording against the fitted simulation and the residuals)."""
    estimates = info["estimates"]
    summary = summary_table((
        ("command", info["command"]), ("recording", info["data"]),
        ("residuals", f"{info['residuals']} ({info['samples']} samples), {info['degrees_of_freedom']} degrees of "
                      "freedom"),
        ("simulations", f"{info['evaluations']} ({info['jacobians']} Jacobians, {info['failed_evaluations']} failed)"),
        ("optimizer", info["optimizer"]),
        ("cost", f"{info['cost_start']:.6g} at the start, {info['cost']:.6g} at the end"),
        ("weighted residual RMS", f"{info['weighted_residual_rms']:.4g} (1 when the residuals are as large as the "
                                  "noise scales)"),
        ("wall time", f"{info['wall_time_s']:.3g} s")))
    rows = []
    for key, est in estimates.items():
        v, s = est["value"], est["stderr"]
        rel = f"{100 * s / abs(v):.2g} %" if v and s is not None and math.isfinite(s) else ""
        unit = units.get(key, "")
        rows.append(f"<tr><td>{e(key)}</td><td class='num'>{v!r}</td><td class='num'>{s:.3g}</td><td>{e(rel)}</td>"
                    f"<td>[{est['ci95'][0]:.6g}, {est['ci95'][1]:.6g}]</td><td class='num'>{est['start']:.6g}</td>"
                    f"<td>[{est['lo']:g}, {est['hi']:g}]{' log' if est['log'] else ''}</td><td>{e(unit)}</td></tr>")
    keys = info["correlation"]["parameters"]
    matrix = info["correlation"]["matrix"]
    corr = "<tr><th></th>" + "".join(f"<th>{e(k)}</th>" for k in keys) + "</tr>"
    for k, row in zip(keys, matrix):
        tds = []
        for r in row:
            shade = f"background:rgba(214,39,40,{min(abs(r), 1.0) * 0.6:.2f})" if r == r else ""
            tds.append(f'<td class="num" style="{shade}">{r:+.3f}</td>')
        corr += f"<tr><th>{e(k)}</th>{''.join(tds)}</tr>"
    matches = "".join(f"<tr><td>{e(m['variable'])}</td><td>{e(m['column'])}</td><td class='num'>"
                      f"{m['noise_scale']:.4g}</td><td>{e(m['noise_scale_from'])}</td><td class='num'>"
                      f"{info['residual_rms'].get(m['column'], math.nan):.4g}</td></tr>" for m in info["matches"])
    notes = "".join(f"<li>{e(x)}</li>" for x in info.get("notes", []))
    body = f"""<h1>fit: {e(', '.join(estimates))}</h1>
{summary}
<h2>Identifiability</h2>
{_warnings(info.get("warnings", []))}
<h2>Estimates</h2>
<p class="hint">Standard errors from the Jacobian at the end, scaled by the residual variance; the 95 % interval
on the parameter's own scale (log for a log-searched one).</p>
<table class="params estimates"><thead><tr><th>parameter</th><th>value</th><th>standard error</th><th>relative</th>
<th>95 % interval</th><th>start</th><th>bounds</th><th>unit</th></tr></thead><tbody>{"".join(rows)}</tbody></table>
<h2>Correlations of the estimates</h2>
<table class="correlation">{corr}</table>
<h2>Matched columns</h2>
<table class="params matches"><thead><tr><th>variable</th><th>column</th><th>noise scale</th><th>from</th>
<th>residual RMS</th></tr></thead><tbody>{matches}</tbody></table>
<h2>Notes</h2>
{"<ul class='notes'>" + notes + "</ul>" if notes else "<p>none</p>"}
<h2>Recording and fit</h2>
<p class="hint">Per matched column: the recording (dots) and the simulation with the estimates (line), then the
residual with +-2 noise scales dashed. Wheel: zoom at the pointer; drag: pan; double click: all.</p>
<div id="charts"></div>"""
    return document("vsj-cosim fit report", body, charts)


def convergence_chart(history: list[dict], percent: bool) -> dict[str, Any]:
    """Each evaluation's objective (feasible ones and the others apart) and the best feasible one so far, over
    the evaluation number (whole ticks); in % when the objective is a fraction, as the terminal prints it."""
    scale = 100.0 if percent else 1.0
    n = [float(row["eval"]) for row in history]
    obj = [scale * row["objective"] if row["objective"] == row["objective"] else None for row in history]
    best, running = [], None
    for row, o in zip(history, obj):
        if row["feasible"] and o is not None and (running is None or o < running):
            running = o
        best.append(running)
    feasible = [o if row["feasible"] else None for row, o in zip(history, obj)]
    other = [o if not row["feasible"] else None for row, o in zip(history, obj)]
    series = [{"name": "evaluation (feasible)", "ref": "objective", "style": "points", "y": feasible},
              {"name": "best feasible so far", "ref": "best", "y": best}]
    if any(v is not None for v in other):
        series.insert(1, {"name": "evaluation (constraint violated or failed)", "ref": "objective", "style": "points",
                          "y": other})
    finite = [o for o in obj if o is not None]
    log = bool(finite) and min(finite) > 0 and max(finite) / min(finite) > 20  # as convergence.png
    return {"title": "Convergence", "xlabel": "evaluation", "xint": True, "ylog": log,
            "ylabel": ("objective [%]" if percent else "objective") + (" (log scale)" if log else ""), "t": n,
            "series": series, "shade": []}


def tune_page(info: dict, percent: bool) -> str:
    """A tune's page from history.json's content: the set-up, the best point against the start, the per-case
    values of a --robust tune at the best point, the convergence chart and the sortable history."""
    show = (lambda v: f"{v:.6g} ({100 * v:.4g} %)" if isinstance(v, float) and v == v else str(v)) if percent \
        else (lambda v: f"{v:.6g}" if isinstance(v, float) else str(v))
    best, start = info["best"], info["start"]
    summary = summary_table((
        ("command", info["command"]), ("scenarios", ", ".join(info["scenarios"])),
        ("method", f"{info['method']} (seed {info['seed']})"),
        ("evaluations", f"{info['evaluations_run']} of at most {info['max_evals']}; {info['stopped']}"),
        ("objective", f"{info['combine']} of " + ", ".join(f"{t['weight']:g} x {t['metric']}" for t in info["terms"])),
        ("constraints", ", ".join(info["constraints"])), ("penalty", f"{info['penalty']:g}"),
        ("robust", f"{info['robust']} over {len(info['cases'])} cases" if info.get("robust") else ""),
        ("best", f"evaluation {best['eval']}: objective {show(best['objective'])}"
                 + ("" if info["best_feasible"] else " -- NO evaluation met every constraint")),
        ("wall time", f"{info['wall_time_s']:.3g} s")))
    bounds = {p["name"]: p for p in info["parameters"]}
    params = "".join(f"<tr><td>{e(k)}</td><td class='num'>{start['params'][k]:.6g}</td><td class='num'>{v!r}</td>"
                     f"<td>[{bounds[k]['lo']:g}, {bounds[k]['hi']:g}]{' log' if bounds[k]['log'] else ''}</td></tr>"
                     for k, v in best["params"].items())
    values = "".join(f"<tr><td>{e(k)}</td><td class='num'>{start[group].get(k, math.nan):.6g}</td>"
                     f"<td class='num'>{v:.6g}</td></tr>"
                     for group in ("terms", "constraints") for k, v in best[group].items())
    cases = ""
    if best.get("cases"):
        labels = list(next(iter(best["cases"].values())).get("terms", {}))
        setting = {c["name"]: c["values"] for c in info.get("cases", [])}
        worst = max(best["cases"], key=lambda k: best["cases"][k]["objective"])
        rows = "".join(
            f"<tr class=\"{'worst' if name == worst else ''}\"><td>{e(name)}</td>"
            f"<td>{e(', '.join(f'{k} = {v}' for k, v in setting.get(name, {}).items()))}</td>"
            f"<td class='num' data-v=\"{_num(c['objective'])}\">{e(show(c['objective']))}</td>"
            + "".join(f"<td class='num'>{c['terms'].get(t, math.nan):.6g}</td>" for t in labels) + "</tr>"
            for name, c in best["cases"].items())
        cases = f"""<h2>Cases at the best point</h2>
<p class="hint">The objective of each case at the best parameters; the {e(info['robust'])} of these is the
objective the search minimized. Marked: the worst case.</p>
<table class="sortable cases"><thead><tr><th>case</th><th>values</th><th>objective</th>
{"".join(f"<th>{e(t)}</th>" for t in labels)}</tr></thead><tbody>{rows}</tbody></table>"""
    keys = [p["name"] for p in info["parameters"]]
    terms = [t["metric"] for t in info["terms"]] + list(info["constraints"])
    metric_values = [{**row["terms"], **row["constraints"]} for row in info["history"]]
    hist = "".join(
        f"<tr class=\"{'best' if row['eval'] == best['eval'] else ''}\"><td data-v=\"{row['eval']}\">{row['eval']}</td>"
        + "".join(f"<td class='num' data-v=\"{_num(row['params'][k])}\">{row['params'][k]:.6g}</td>" for k in keys)
        + f"<td class='num' data-v=\"{_num(row['objective'])}\">{e(show(row['objective']))}</td>"
        f"<td>{'yes' if row['feasible'] else 'no'}</td>"
        + "".join(f"<td class='num'>{got.get(t, math.nan):.6g}</td>" for t in terms)
        + f"<td>{e(row['error'][:200])}</td></tr>" for row, got in zip(info["history"], metric_values))
    body = f"""<h1>tune: {e(', '.join(keys))}</h1>
{summary}
<h2>Best parameters</h2>
<table class="params best"><thead><tr><th>parameter</th><th>start</th><th>best</th><th>bounds</th></tr></thead>
<tbody>{params}</tbody></table>
<table class="params values"><thead><tr><th>term or constraint</th><th>at the start</th><th>at the best</th></tr>
</thead>
<tbody>{values}</tbody></table>
{cases}
<h2>Search</h2>
<p class="hint">Every evaluation's objective{" in %" if percent else ""} and the best feasible one so far. Wheel:
zoom at the pointer; drag: pan; double click: all.</p>
<div id="charts"></div>
<h2>History</h2>
<p class="hint">Click a column's head to sort by it; marked: the best evaluation. history.csv has every value in
full precision.</p>
<table class="sortable history"><thead><tr><th>eval</th>{"".join(f"<th>{e(k)}</th>" for k in keys)}
<th>objective</th><th>feasible</th>{"".join(f"<th>{e(t)}</th>" for t in terms)}<th>error</th></tr></thead>
<tbody>{hist}</tbody></table>"""
    return document("vsj-cosim tune report", body, [convergence_chart(info["history"], percent)])
