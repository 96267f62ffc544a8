"""report.html of one run: a single self-contained page (no network: the data and the small script that draws it
are inline, no library) with the scenario summary, the metrics table with pass/fail against the bounds the
scenario states, the notes, and zoomable charts of the recorded signals.

Charts are drawn as SVG by the inline script from JSON embedded in the page. Each chart's samples are the
envelope decimation of output.decimate over that chart's own series (the samples where one of them has its
minimum or maximum in each of HTML_BUCKETS slices of the run, first and last included): every peak and edge of
a long run stays where it was, at 2 x HTML_BUCKETS samples per series of the chart at most; zoomed in further
than one slice, the chart shows those extremes joined by straight lines, and results.csv holds every sample."""
from __future__ import annotations

import html
import json
import re
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np

from ..master.run import Result
from ..system.scenario import PlotSpec, Scenario
from ..system.settings import model_settings
from .atomic import write_text
from .decimate import keep_indices
from .plot_specs import TrackingErrorSpec, run_plots, saturation_flags
# the text report's own value formatting and metric type, wherever the package keeps them: the page says what
# the terminal says
from .report import MAIN_QUANTITIES, MetricResult, fmt

# 10 000 slices: a 1 000 000-step run keeps one extreme pair every 100 samples, enough to see each slip of a
# stick-slip cycle of a few ms at 1 ms steps; 2 x 10 000 numbers a series of about 10 characters each
HTML_BUCKETS = 10_000
DIGITS = 9  # significant digits of the embedded samples: far below a chart's resolution, exact enough to read off

# "< 5 %", "<= 0.02", "> 1.5 rad/s": a bound the scenario's `paper` table states for a quantity
BOUND_RE = re.compile(r"^\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*(%?)\s*(.*)$")


def bound_verdict(value: float, stated: Any) -> tuple[str, str]:
    """("pass" | "fail" | "", the bound as read) for a stated `paper` value: an inequality ("< 5 %") is a bound
    the value must meet; a bare number is the paper's published value, compared by eye, not judged."""
    if not isinstance(stated, str):
        return "", ""
    m = BOUND_RE.match(stated)
    if not m or value != value:
        return "", ""
    op, number, percent, _rest = m.groups()
    try:
        limit = float(number) / (100.0 if percent else 1.0)
    except ValueError:
        return "", ""
    ok = {"<": value < limit, "<=": value <= limit, ">": value > limit, ">=": value >= limit}[op]
    return ("pass" if ok else "fail"), stated.strip()


def judge(m: MetricResult, quantity: str, value: float) -> tuple[str, str]:
    """(verdict, the bound as shown) of a value of one of the metric's quantities: the scenario's own bound
    (value <= bound) where the metric carries one, else an inequality its `paper` table states. A Monte Carlo
    page judges its statistics (mean, p50, p95) by the same rule as a run's value."""
    own = getattr(m, "bound", None) or {}
    if quantity in own:
        return ("pass" if value <= own[quantity] else "fail"), f"<= {fmt(own[quantity], m.units.get(quantity, ''))}"
    verdict, bound = bound_verdict(value, m.paper.get(quantity, ""))
    return verdict, f"{bound} (the paper's)" if bound else ""


def metric_rows(metrics: list[MetricResult]) -> list[dict[str, str]]:
    """One row per main quantity: ours, the paper's value, the bound it is judged against and the verdict. The
    scenario's own bound (a metric's `bound`, value <= bound, where the metrics carry one) comes first; else
    an inequality the `paper` table states ("< 5 %")."""
    rows = []
    for m in metrics:
        own = getattr(m, "bound", None) or {}
        if not m.values:
            rows.append({"metric": m.name, "quantity": "", "ours": m.note or "n/a", "paper": "", "bound": "",
                         "verdict": "fail" if own else ""})
            continue
        for q in MAIN_QUANTITIES.get(m.kind, list(m.values)):
            if q not in m.values:
                continue
            unit = m.units.get(q, "")
            stated = m.paper.get(q, "")
            verdict, bound = judge(m, q, m.values[q])
            rows.append({"metric": m.name, "quantity": q, "ours": fmt(m.values[q], unit),
                         "paper": fmt(stated, unit) if stated != "" else "", "bound": bound, "verdict": verdict})
    return rows


def json_samples(y: np.ndarray, idx: np.ndarray) -> list[float | None]:
    """The samples y[idx] to DIGITS significant digits, None where not finite (JSON has no NaN)."""
    v = np.asarray(y, dtype=float)[idx]
    finite = np.isfinite(v)
    out = round_significant(np.where(finite, v, 0.0)).tolist()
    for i in np.flatnonzero(~finite):
        out[i] = None
    return out


def round_significant(v: np.ndarray) -> np.ndarray:
    """Each value to DIGITS significant digits as the double nearest that decimal, so that JSON prints it short.
    Vectorized (a loop of f"{x:.9g}" took 0.9 s of a 1M-row run's report): the rounded integer of DIGITS digits is
    exact, and so is 10**k for k <= 22, so one correctly rounded division or product makes the nearest double. A
    value within a hair of a rounding tie may round the other way than decimal arithmetic would: either way within
    half a unit of the last digit. Magnitudes that need a power beyond 10**22 are formatted one by one."""
    with np.errstate(divide="ignore"):
        exponent = np.floor(np.log10(np.abs(v)))
    exponent = np.where(np.isfinite(exponent), exponent, 0.0)  # zeros
    keep = DIGITS - 1 - exponent  # decimals to keep (negative: round to tens, hundreds ...)
    exact = np.abs(keep) <= 22
    k = np.where(exact, keep, 0.0)
    up = 10.0 ** np.abs(k)
    out = np.where(k >= 0, np.round(v * up) / up, np.round(v / up) * up)
    for i in np.flatnonzero(~exact):
        out[i] = float(f"{v[i]:.{DIGITS}g}")
    return out


def chart_indices(n: int, arrays: list[np.ndarray]) -> np.ndarray:
    """The samples one chart keeps: every extreme of its own series in each slice (the envelope)."""
    return np.arange(n) if n <= 4 * HTML_BUCKETS else keep_indices(arrays, n, HTML_BUCKETS)


def _chart(spec: PlotSpec, result: Result, flags: list[str]) -> dict[str, Any]:
    """One chart's JSON: its title, y label, time samples and series (SI units; a tracking error in %), decimated
    on its own series (a chart of one series keeps 2 x HTML_BUCKETS samples, not those of every other chart)."""
    series = []
    shown = [f for f in flags if f in result.values and np.any(np.asarray(result.values[f], dtype=float) > 0.5)]
    if isinstance(spec, TrackingErrorSpec):
        y = np.asarray(result.values[spec.series[0]], dtype=float)
        r = np.asarray(result.values[spec.reference], dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            error = 100.0 * np.abs(y - r) / np.abs(r)
        idx = chart_indices(len(result.time), [error, *(result.values[f] for f in shown)])
        series.append({"name": spec.labels[0] if spec.labels else spec.series[0], "ref": spec.series[0],
                       "y": json_samples(error, idx)})
        ylabel = "relative tracking error [%]"
    else:
        idx = chart_indices(len(result.time), [result.values[r] for r in [*spec.series, *shown] if r in result.values])
        units = sorted({result.units.get(ref, "") for ref in spec.series if result.units.get(ref, "")})
        for i, ref in enumerate(spec.series):
            if ref in result.values:
                series.append({"name": spec.labels[i] if spec.labels else ref, "ref": ref,
                               "y": json_samples(result.values[ref], idx)})
        ylabel = f"{spec.ylabel or ''} [{' / '.join(units) or '1'}]".strip()
    shade = [{"name": f, "on": [1 if v else 0 for v in json_samples(result.values[f], idx)]} for f in shown]
    title = (f"As the paper's Fig. {spec.figure}: " if spec.figure else "") + spec.title
    return {"title": title, "ylabel": ylabel, "t": json_samples(np.asarray(result.time, dtype=float), idx),
            "series": series, "shade": shade}


def charts(sc: Scenario, result: Result) -> list[dict[str, Any]]:
    """The run's figures as charts, then one chart per recorded numeric signal no figure shows."""
    flags = saturation_flags(sc)
    specs = run_plots(sc)
    shown = {ref for s in specs for ref in s.series}
    rest = [ref for ref in sc.experiment.record if ref in result.values and ref not in shown and ref not in flags
            and np.asarray(result.values[ref]).dtype.kind in "fiub"]
    specs = specs + [PlotSpec(title=f"{ref} (recorded)", series=[ref]) for ref in rest]
    return [_chart(s, result, flags) for s in specs if all(r in result.values for r in s.series)]


def page(sc: Scenario, result: Result, metrics: list[MetricResult], combination: str = "",
         overrides: list[str] | None = None) -> str:
    e = html.escape
    status = {"error": "failed"}.get(result.status, result.status)
    head = [("scenario", sc.name + (f", combination {combination}" if combination else "")),
            ("description", sc.description), ("compare with the paper's", sc.study.paper),
            *((f"{inst} settings", ", ".join(f"{k} = {v}" for k, v in kv.items()))
              for inst, kv in model_settings(sc).items()),
            ("time", f"{sc.experiment.start_time:g} .. {sc.experiment.stop_time:g} s, communication step {sc.experiment.step:g} s, "
                     f"{result.steps} steps done"),
            ("algorithm", f"{result.algorithm}, order {' -> '.join(result.order)}"),
            ("status", status + (f": {result.error}" if result.error else "")),
            ("overridden", "; ".join(overrides or [])), ("wall time", f"{result.wall_time:.3g} s ({result.engine} loop)")]
    rows = metric_rows(metrics)
    table = "".join(
        f'<tr class="{r["verdict"]}"><td>{e(r["metric"])}</td><td>{e(r["quantity"])}</td><td>{e(r["ours"])}</td>'
        f'<td>{e(r["paper"])}</td><td>{e(r["bound"])}</td><td>{e(r["verdict"] or "-")}</td></tr>' for r in rows)
    notes = [*sc.study.notes, *(f"{m.name}: {m.note}" for m in metrics if m.note)]
    body = f"""<h1>{e(sc.name)}{e(f" ({combination})" if combination else "")}</h1>
{summary_table(head)}
<h2>Metrics</h2>
<p class="hint">pass/fail: against the scenario's own bound, else an inequality its paper values state
(<code>paper = {{ mean = "&lt; 5 %" }}</code>); a bare number is the paper's published value, beside ours, not
judged.</p>
<table class="metrics"><thead><tr><th>metric</th><th>quantity</th><th>ours</th><th>paper</th><th>bound</th>
<th>verdict</th></tr></thead>
<tbody>{table or '<tr><td colspan="6">no metrics</td></tr>'}</tbody></table>
<h2>Notes</h2>
{"<ul class='notes'>" + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ul>" if notes else "<p>none</p>"}
<h2>Signals</h2>
<p class="hint">Wheel: zoom the time axis at the pointer; drag: pan; double click: the whole run. Shaded: a
saturation flag is true. Samples: every extreme of each of {HTML_BUCKETS} slices of the run (results.csv has all).</p>
<div id="charts"></div>"""
    return document(f"{sc.name}: vsj-cosim run report", body, charts(sc, result))


def sweep_page(sc: Scenario, rows: list[tuple[str, list[MetricResult], str]], folders: list[str | None],
               runs: list[tuple[str, Result]], overrides: list[str] | None = None) -> str:
    """The sweep's page: one row per combination (linked to its own report.html), each metric quantity with
    its verdict, the notes, and the sweep's figures as charts, one curve per combination."""
    e = html.escape
    cols: list[tuple[str, str]] = []
    for _label, metrics, _err in rows:
        for r in metric_rows(metrics):
            if r["quantity"] and (r["metric"], r["quantity"]) not in cols:
                cols.append((r["metric"], r["quantity"]))
    head = "".join(f"<th>{e(m)}: {e(q)}</th>" for m, q in cols)
    lines = []
    for (label, metrics, err), folder in zip(rows, folders):
        cells = {(r["metric"], r["quantity"]): r for r in metric_rows(metrics)}
        name = f'<a href="{e(quote(folder))}/report.html">{e(label)}</a>' if folder else e(label)
        tds = "".join(f'<td class="{cells[c]["verdict"]}">{e(cells[c]["ours"])}'
                      f'{" (" + cells[c]["verdict"] + ")" if cells[c]["verdict"] else ""}</td>' if c in cells
                      else "<td>n/a</td>" for c in cols)
        lines.append(f"<tr><td>{name}</td>{tds}<td>{e(err[:200]) if err else ''}</td></tr>")
    bounds = {}
    for _label, metrics, _err in rows:
        for r in metric_rows(metrics):
            if r["bound"] or r["paper"]:
                bounds[(r["metric"], r["quantity"])] = r["bound"] or r["paper"]
    paper = "<tr><td>paper / bound</td>" + "".join(f"<td>{e(bounds.get(c, '-'))}</td>" for c in cols) + "<td></td></tr>"
    charts_ = []
    for spec in run_plots(sc):
        series = []
        for label, result in runs:
            if isinstance(spec, TrackingErrorSpec):
                if spec.series[0] in result.values and spec.reference in result.values:
                    y, r = (np.asarray(result.values[k], dtype=float) for k in (spec.series[0], spec.reference))
                    with np.errstate(divide="ignore", invalid="ignore"):
                        values = 100.0 * np.abs(y - r) / np.abs(r)
                    every = np.arange(len(y))
                    series.append({"name": label, "ref": spec.series[0], "t": json_samples(result.time, every),
                                   "y": json_samples(values, every)})
                continue
            for i, ref in enumerate(spec.series):
                if ref in result.values:
                    n = np.arange(len(result.time))
                    name = label if len(spec.series) == 1 else f"{label}: {spec.labels[i] if spec.labels else ref}"
                    series.append({"name": name, "ref": ref, "t": json_samples(result.time, n),
                                   "y": json_samples(result.values[ref], n)})
        if series:
            units = sorted({r.units.get(ref, "") for _l, r in runs for ref in spec.series if r.units.get(ref, "")})
            ylabel = "relative tracking error [%]" if isinstance(spec, TrackingErrorSpec) else \
                f"{spec.ylabel or ''} [{' / '.join(units) or '1'}]".strip()
            charts_.append({"title": (f"As the paper's Fig. {spec.figure}: " if spec.figure else "") + spec.title,
                            "ylabel": ylabel, "t": series[0]["t"], "series": series, "shade": []})
    summary = summary_table((
        ("scenario", sc.name), ("description", sc.description), ("compare with the paper's", sc.study.paper),
        ("sweep", f"{len(rows)} combinations ({sc.study.sweep_mode} of {', '.join(sc.study.sweep)})"),
        ("overridden", "; ".join(overrides or []))))
    notes = "".join(f"<li>{e(n)}</li>" for n in sc.study.notes)
    body = f"""<h1>{e(sc.name)}: sweep</h1>
{summary}
<h2>Metrics per combination</h2>
<p class="hint">Each combination's own page: its name. pass/fail: against a bound the scenario states.</p>
<table class="metrics sweep"><thead><tr><th>combination</th>{head}<th>error</th></tr></thead>
<tbody>{"".join(lines)}{paper if bounds else ""}</tbody></table>
<h2>Notes</h2>
{"<ul class='notes'>" + notes + "</ul>" if notes else "<p>none</p>"}
<h2>Figures</h2>
<p class="hint">Wheel: zoom the time axis at the pointer; drag: pan; double click: the whole run. The samples
are those the PNG figures use (every extreme of each slice of a long run).</p>
<div id="charts"></div>"""
    return document(f"{sc.name}: vsj-cosim sweep report", body, charts_)


def document(title: str, body: str, charts_: list[dict[str, Any]] | None = None) -> str:
    """A whole page around its body (which holds <div id="charts"> where it has charts): the style, the charts'
    data and the script that draws them, and the one that sorts a table of class "sortable" by a column."""
    data = json.dumps(charts_ or [], separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>{CSS}</style></head><body>
{body}
<script type="application/json" id="chart-data">{data}</script>
<script>{SCRIPT}</script>
<script id="sort">{SORT_SCRIPT}</script>
</body></html>
"""


def summary_table(pairs) -> str:
    """The key/value table at the top of a page; a pair with an empty value is left out."""
    e = html.escape
    return '<table class="summary">' + "".join(f"<tr><th>{e(k)}</th><td>{e(str(v))}</td></tr>" for k, v in pairs
                                               if v not in ("", None, [])) + "</table>"


def write_report(path: Path, sc: Scenario, result: Result, metrics: list[MetricResult], combination: str = "",
                 overrides: list[str] | None = None) -> None:
    write_text(path, page(sc, result, metrics, combination, overrides))


CSS = """body{font-family:sans-serif;margin:1.5em;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left;
vertical-align:top}table.summary th{background:#f4f4f4}tr.pass td:last-child{background:#d9f2d9}
tr.fail td:last-child{background:#f7d4d4}td.pass{background:#d9f2d9}td.fail{background:#f7d4d4}.hint{color:#666;font-size:.9em}.chart{margin:1em 0}
.chart h3{font-size:1em;margin:.2em 0}svg{border:1px solid #ddd;background:#fff;cursor:crosshair;
user-select:none}.legend span{margin-right:1em;font-size:.85em}table.sortable th{cursor:pointer}
.warning{background:#fff3cd;padding:.3em .6em}td.num{text-align:right}.wide{overflow-x:auto}tr.best td{background:#e3f2e3}tr.worst td{background:#f7e0e0}"""

# Sorts the body of a table of class "sortable" by the clicked column (numbers by the value in data-v, else the
# text), the second click the other way round.
SORT_SCRIPT = r"""
(function(){
for(const t of document.querySelectorAll('table.sortable')){const cells=t.tHead.rows[0].cells;
 for(let i=0;i<cells.length;i++){cells[i].title='sort';cells[i].addEventListener('click',()=>{
  const up=cells[i].dataset.up!=='1';cells[i].dataset.up=up?'1':'0';const body=t.tBodies[0];
  const key=r=>{const c=r.cells[i];if(!c)return '';const v=c.dataset.v;return v!==undefined&&v!==''?parseFloat(v):c.textContent;};
  const rows=Array.from(body.rows).sort((p,q)=>{const a=key(p),b=key(q);
   const n=(typeof a==='number'&&typeof b==='number')?a-b:String(a).localeCompare(String(b));return up?n:-n;});
  for(const r of rows)body.appendChild(r);});}}
})();
"""

# Draws each chart as an SVG: axes with ticks, one polyline per series, shaded spans; zoom and pan on time.
SCRIPT = r"""
(function(){
const W=1000,H=300,L=70,R=10,T=10,B=30,COLORS=['#1f77b4','#ff7f0e','#2ca02c','#d62728','#9467bd','#8c564b'];
const NS='http://www.w3.org/2000/svg';
function el(n,a,p){const e=document.createElementNS(NS,n);for(const k in a)e.setAttribute(k,a[k]);if(p)p.appendChild(e);return e;}
function ticks(a,b,n,whole){const s=Math.pow(10,Math.floor(Math.log10((b-a)/n||1)));let st=s;for(const m of [1,2,5,10]){if((b-a)/(s*m)<=n){st=s*m;break;}}
 if(whole&&st<1)st=1;/* counted things (evaluations): whole ticks only */
 const out=[];for(let v=Math.ceil(a/st)*st;v<=b+st*1e-9;v+=st)out.push(+v.toPrecision(12));return out;}
function range(t,x0,x1){let lo=0,hi=t.length-1;while(lo<hi&&t[lo+1]<x0)lo++;while(hi>lo&&t[hi-1]>x1)hi--;return [lo,hi];}
function draw(c,svg,x0,x1){
 while(svg.firstChild)svg.removeChild(svg.firstChild);
 const t=c.t,[lo,hi]=range(t,x0,x1),F=c.ylog?(v=>v>0?Math.log10(v):null):(v=>v);/* log: drawn in decades */
 let y0=Infinity,y1=-Infinity;for(const s of c.series){const st=s.t||t,[a,b]=range(st,x0,x1);
  for(let i=a;i<=b;i++){const v=F(s.y[i]);if(v!==null){if(v<y0)y0=v;if(v>y1)y1=v;}}}
 if(!(y1>y0)){y0=(isFinite(y0)?y0:0)-1;y1=y0+2;}const pad=(y1-y0)*0.05;y0-=pad;y1+=pad;
 const X=v=>L+(v-x0)/(x1-x0)*(W-L-R),Y=v=>T+(y1-v)/(y1-y0)*(H-T-B);
 for(const s of c.shade){let start=null;for(let i=lo;i<=hi+1;i++){const on=i<=hi&&s.on[i];
  if(on&&start===null)start=i;if(!on&&start!==null){const a=X(Math.max(t[start],x0)),b=X(Math.min(t[Math.min(i,t.length-1)],x1));
  el('rect',{x:a,y:T,width:Math.max(b-a,1),height:H-T-B,fill:'#d62728','fill-opacity':0.15},svg);start=null;}}}
 for(const v of ticks(x0,x1,10,c.xint)){el('line',{x1:X(v),x2:X(v),y1:T,y2:H-B,stroke:'#eee'},svg);
  el('text',{x:X(v),y:H-B+16,'text-anchor':'middle','font-size':11},svg).textContent=v;}
 for(const v of ticks(y0,y1,6,c.ylog)){el('line',{x1:L,x2:W-R,y1:Y(v),y2:Y(v),stroke:'#eee'},svg);
  el('text',{x:L-4,y:Y(v)+4,'text-anchor':'end','font-size':11},svg).textContent=c.ylog?+Math.pow(10,v).toPrecision(3):+v.toPrecision(6);}
 el('rect',{x:L,y:T,width:W-L-R,height:H-T-B,fill:'none',stroke:'#888'},svg);
 el('text',{x:(L+W)/2,y:H-2,'text-anchor':'middle','font-size':12},svg).textContent=c.xlabel||'time [s]';
 el('text',{x:12,y:(T+H-B)/2,'text-anchor':'middle','font-size':12,transform:'rotate(-90 12 '+(T+H-B)/2+')'},svg).textContent=c.ylabel;
 c.series.forEach((s,k)=>{const st=s.t||t,[a,b]=range(st,x0,x1),dots=s.style==='points';let d='',pen=false;
  for(let i=a;i<=b;i++){const v=F(s.y[i]);if(v===null){pen=false;continue;}
  d+=(dots?'M':(pen?'L':'M'))+X(st[i]).toFixed(1)+' '+Y(v).toFixed(1)+(dots?'m-1.6 0a1.6 1.6 0 1 0 3.2 0a1.6 1.6 0 1 0 -3.2 0':'');pen=true;}
  const col=COLORS[k%COLORS.length],a2={d:d,fill:dots?col:'none',stroke:col,'stroke-width':1.2};
  if(s.dash)a2['stroke-dasharray']='5 3';el('path',a2,svg);});
}
const data=JSON.parse(document.getElementById('chart-data').textContent),root=document.getElementById('charts');
data.forEach((c,n)=>{
 const div=document.createElement('div');div.className='chart';root.appendChild(div);
 const h=document.createElement('h3');h.textContent=c.title;div.appendChild(h);
 const svg=el('svg',{viewBox:'0 0 '+W+' '+H,width:'100%'},div);
 const leg=document.createElement('div');leg.className='legend';div.appendChild(leg);
 c.series.forEach((s,k)=>{const sp=document.createElement('span');sp.style.color=COLORS[k%COLORS.length];sp.textContent='\u2014 '+s.name;leg.appendChild(sp);});
 c.shade.forEach(s=>{const sp=document.createElement('span');sp.style.color='#d62728';sp.textContent='\u25a0 '+s.name+' true';leg.appendChild(sp);});
 const full=[Math.min(...[c.t,...c.series.map(s=>s.t||c.t)].map(a=>a[0])),
  Math.max(...[c.t,...c.series.map(s=>s.t||c.t)].map(a=>a[a.length-1]))];
 if(!(full[1]>full[0]))full[1]=full[0]+1;/* one sample (a run that failed at its first step): a unit span */let view=full.slice();draw(c,svg,view[0],view[1]);
 const at=(ev,v)=>{const r=svg.getBoundingClientRect();return v[0]+((ev.clientX-r.left)/r.width*W-L)/(W-L-R)*(v[1]-v[0]);};
 svg.addEventListener('wheel',ev=>{ev.preventDefault();const x=at(ev,view),f=ev.deltaY<0?0.8:1.25;
  let a=x-(x-view[0])*f,b=x+(view[1]-x)*f;a=Math.max(a,full[0]);b=Math.min(b,full[1]);if(b-a>0){view=[a,b];draw(c,svg,a,b);}});
 let drag=null;svg.addEventListener('mousedown',ev=>{drag={x:at(ev,view),v:view.slice()};});
 window.addEventListener('mouseup',()=>{drag=null;});
 svg.addEventListener('mousemove',ev=>{if(!drag)return;const dx=at(ev,drag.v)-drag.x;let a=drag.v[0]-dx,b=drag.v[1]-dx;
  if(a<full[0]){b+=full[0]-a;a=full[0];}if(b>full[1]){a-=b-full[1];b=full[1];}view=[a,b];draw(c,svg,a,b);});
 svg.addEventListener('dblclick',()=>{view=full.slice();draw(c,svg,view[0],view[1]);});
});
})();
"""
