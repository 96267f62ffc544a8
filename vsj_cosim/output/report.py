"""Text output of a run: header (algorithm, order, deviations) and the metrics table with the paper's values."""
from __future__ import annotations

from ..master.algorithms import algorithm
from ..master.run import plan_order
from ..result import MetricResult
from ..units import format_value as fmt
from ..system.scenario import Scenario
from ..system.settings import model_settings

MAIN_QUANTITIES = {"tracking": ["mean", "rms", "max"], "step": ["overshoot", "rise_time", "settling_time"],
                   "final_value": ["value", "relative_error"], "value_at": ["value"]}


NOTE_WIDTH = 110
NOTES_DOC = "docs/model.md"


def short_note(note: str, width: int = NOTE_WIDTH) -> str:
    """A note cut to one line at a word boundary (the full text is in metrics.json)."""
    text = " ".join(note.split())
    if len(text) <= width:
        return text
    cut = text[:width - 3].rsplit(" ", 1)[0].rstrip(",;:")
    return cut + "..."


def header(sc: Scenario, n_runs: int = 1, overrides: list[str] | tuple[str, ...] = ()) -> list[str]:
    """What will run: the effective time grid, algorithm and order, the overrides (with the file's values),
    the sweep, and the scenario's notes one line each."""
    order, reason = plan_order(sc)
    name = f"scenario {sc.name}" + (" (with overrides)" if overrides else "")
    lines = [f"{name}: {sc.description}" if sc.description else name]
    if overrides:
        lines.append(f"  overridden: {'; '.join(overrides)}")
    if sc.study.paper:
        lines.append(f"  compare with the paper's: {sc.study.paper}" +
                     (" (with the file's values)" if overrides else ""))
    exp = sc.experiment
    lines.append(f"  time: {exp.start_time:g} .. {exp.stop_time:g} s, communication step {exp.step:g} s "
                 f"({exp.n_steps} steps)")
    lines.append(f"  algorithm: {algorithm(exp.algorithm).report(order, reason)}")
    ratios = {n: spec.step_ratio for n, spec in sc.system.instances.items() if getattr(spec, "step_ratio", 1) > 1}
    if ratios:
        lines.append("  multi-rate: " + ", ".join(f"{n} steps every {r} steps ({r * exp.step:g} s)"
                                                  for n, r in ratios.items()))
    if exp.adaptive is not None:
        a = exp.adaptive
        lines.append(f"  adaptive communication step: tolerance {a.tolerance:g}, {a.min_step:g} .. {a.max_step:g} s "
                     f"(rows every {exp.step:g} s)")
    for inst, settings in model_settings(sc).items():  # what decides the model: stated, never guessed
        lines.append(f"  {inst}: " + ", ".join(f"{k} = {v}" for k, v in settings.items()))
    if n_runs > 1:
        lines.append(f"  sweep: {n_runs} combinations ({sc.study.sweep_mode} of "
                     f"{', '.join(sc.study.sweep)})")
    for note in sc.study.notes:
        lines.append(f"  NOTE: {short_note(note)}")
    if sc.study.notes:
        lines.append(f"  (notes in full: metrics.json; the deviations from the paper: {NOTES_DOC})")
    return lines


def _verdict(m: MetricResult, q: str) -> str:
    """'pass (<= 1 %)' / 'FAIL (> 1 %)' against the scenario's bound, '' where it states none."""
    if q not in m.bound:
        return ""
    bound = fmt(m.bound[q], m.units.get(q, ""))
    return f"pass (<= {bound})" if m.passed()[q] else f"FAIL (> {bound})"


def metrics_table(metrics: list[MetricResult]) -> list[str]:
    rows = [("metric", "ours", "paper", "bound")]
    for m in metrics:
        if not m.values:
            rows.append((m.name, m.note or "n/a", "", "FAIL (not computed)" if m.bound else ""))
            continue
        for q in MAIN_QUANTITIES.get(m.kind, list(m.values)):
            if q not in m.values:
                continue
            paper = m.paper.get(q, "")
            rows.append((f"{m.name}: {q}", fmt(m.values[q], m.units.get(q, "")),
                         fmt(paper, m.units.get(q, "")) if paper != "" else "-", _verdict(m, q)))
    bounded = any(m.bound for m in metrics)
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    w2 = max(len(r[2]) for r in rows)
    lines = [f"  {a:<{w0}}  {b:>{w1}}  {c:<{w2}}  {d}".rstrip() if bounded else f"  {a:<{w0}}  {b:>{w1}}  {c}".rstrip()
             for a, b, c, d in rows]
    lines.insert(1, "  " + "-" * (w0 + w1 + w2 + (22 if bounded else 6)))
    notes = [f"  note: {m.name}: {m.note}" for m in metrics if m.note and m.values]
    return lines + notes


def sweep_table(rows: list[tuple[str, list[MetricResult], str]]) -> list[str]:
    """One line per combination: label, then each metric's main quantities; the paper column once at the end."""
    cols: list[tuple[str, str]] = []
    for _label, metrics, _err in rows:
        for m in metrics:
            for q in MAIN_QUANTITIES.get(m.kind, list(m.values)):
                if q in m.values and (m.name, q) not in cols:
                    cols.append((m.name, q))
    head = ["combination"] + [f"{n}: {q}" for n, q in cols]
    table = [head]
    for label, metrics, err in rows:
        by = {(m.name, q): fmt(v, m.units.get(q, "")) for m in metrics for q, v in m.values.items()}
        table.append([label] + [by.get(c, "n/a") for c in cols] + ([f"FAILED: {err[:60]}"] if err else []))
    paper = {}
    for _label, metrics, _err in rows:
        for m in metrics:
            for q, v in m.paper.items():
                paper[(m.name, q)] = fmt(v, m.units.get(q, ""))
    if paper:
        table.append(["paper"] + [paper.get(c, "-") for c in cols])
    widths = [max(len(r[i]) for r in table if i < len(r)) for i in range(len(head))]
    lines = [("  " + "  ".join(c.ljust(widths[i]) if i < len(widths) else c for i, c in enumerate(r))).rstrip()
             for r in table]
    lines.insert(1, "  " + "-" * (sum(widths) + 2 * len(widths)))
    return lines
