"""``index.html``: the leaderboard as one page to browse, offline, from the file system.

The page is self-contained: inline CSS, a few lines of inline JavaScript and inline SVG
charts drawn here from the results (no network, no server, no library). Per scenario:

- the ranked table, sortable by any column (click a header; click again to reverse);
- the task cost of every agent with its 95 % interval (a family: its IQM over runs);
- the error-effort plane (depth MSE against the RMS thrust about the hover trim, log
  axes, intervals) with contours of the task cost's depth and thrust terms,
  ``depth_weight * MSE_z + 2 * thrust_weight * (RMS_trim^2 + T_0^2)`` (the cost of an
  agent whose pitch stays level and whose thrust deviates about the trim ``T_0`` with
  zero mean), each point labelled with its rank;
- the first seed's depth error ``z - z_ref``, pitch and T3/T4 thrust against time, an
  agent shown or hidden by its check box;
- the PNG plots and the GIFs of ``--video`` when they were written (relative links to
  files that exist), and links to the md, csv and json files.

Each agent keeps one colour everywhere (:mod:`rov_gym.eval.colors`).
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from rov_gym.atomic import atomic_write_text
from rov_gym.eval.colors import agent_colors
from rov_gym.eval.plots import contour_levels, task_cost_weights
from rov_gym.eval.runner import Leaderboard

#: (metric, column title, unit) of the page's tables.
TABLE_COLUMNS = (
    ("cost", "task cost", ""),
    ("mse_z", "MSE z", "m²"),
    ("mse_pitch", "MSE pitch", "deg²"),
    ("rms_t3", "RMS T3", "N"),
    ("rms_t4", "RMS T4", "N"),
    ("rms_trim", "RMS T3-T4 about trim", "N"),
    ("max_abs_ez", "max |e_z|", "m"),
    ("saturation", "saturated", "%"),
    ("step_us", "step", "µs"),
    ("step_us_p99", "step p99", "µs"),
)
PAGE = "index.html"
_W, _H = 640, 360  # chart size (px)
_M = {"l": 70, "r": 20, "t": 30, "b": 45}  # margins


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: float | None, digits: int = 4) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g}"


def _short(name: str, n: int = 22) -> str:
    """A label of at most ``n`` characters (the end of a long path kept)."""
    return name if len(name) <= n else "…" + name[-(n - 1) :]


def _stat(board: Leaderboard, s: Any, metric: str) -> tuple[float, Any]:
    fam = board.family(s.agent, s.scenario)
    if fam is not None:
        return fam["iqm"][metric], fam["iqm_ci95"][metric]
    return s.means[metric], s.ci95[metric]


# -------------------------------------------------------------------------- tables
def _ci_html(mean: float | None, ci: Any, scale: float = 1.0) -> str:
    text = _num(None if mean is None else mean * scale)
    if ci is not None:
        text += f"<br><small>[{_num(ci[0] * scale, 3)}, {_num(ci[1] * scale, 3)}]</small>"
    return text


def _table(board: Leaderboard, scenario: str, colors: dict) -> str:
    from rov_gym.eval.optimal_ref import mode, summary
    from rov_gym.eval.verdict import row_excess

    excess = mode(board) != "off"
    cols = list(TABLE_COLUMNS)
    head = ["rank", "agent"] + [f"{t} ({u})" if u else t for _, t, u in cols] + ["early"]
    if excess:
        head.insert(3, "excess over optimal")
    cells = "".join(
        f'<th data-col="{i}" title="click to sort">{_e(h)}</th>' for i, h in enumerate(head)
    )
    rows = []
    if excess:
        ref = summary(board, scenario)
        text = _ci_html(ref["cost"], ref["cost_ci95"]) if ref["cost"] is not None else ""
        note = f"<br><small>{_e(ref['text'])}</small>" if ref["text"] else ""
        v = repr(ref["cost"]) if ref["cost"] is not None else ""
        rest = "".join('<td data-v="">-</td>' for _ in head[4:])
        rows.append(f'<tr class="reference" data-agent="optimal"><td data-v="0">ref</td>'
                    f'<td data-v="optimal">optimal (reference)</td><td class="ref" data-v="{v}">{text}'
                    f'{note}</td><td data-v="">-</td>{rest}</tr>')  # fmt: skip
    for rank, s in enumerate(board.ranked(scenario), start=1):
        fam = board.family(s.agent, s.scenario)
        label = s.agent if fam is None else f"{s.agent} ×{fam['runs']} runs"
        tds = [f'<td data-v="{rank}">{rank}</td>',
               f'<td data-v="{_e(s.agent)}"><span class="sw" style="background:'
               f'{colors[s.agent]}"></span>{_e(label)}</td>']  # fmt: skip
        for m, _, _ in cols:
            mean, ci = _stat(board, s, m)
            scale = 100.0 if m == "saturation" else 1.0
            v = mean if mean is not None and math.isfinite(mean) else ""
            tds.append(f'<td data-v="{v!r}">{_ci_html(mean, ci, scale)}</td>')
        if excess:
            ex = row_excess(board, s)
            if ex is None:
                tds.insert(3, '<td data-v="">no bound</td>')
            else:
                tds.insert(3, f'<td data-v="{ex["excess"]!r}">'
                              f"{_ci_html(ex['excess'], ex['excess_ci95'])}</td>")  # fmt: skip
        frac = s.early_terminations / s.episodes if s.episodes else 0.0
        tds.append(f'<td data-v="{frac!r}">{s.early_terminations}/{s.episodes}</td>')
        rows.append(f'<tr data-agent="{_e(s.agent)}">{"".join(tds)}</tr>')
    return (
        f'<div class="scroll"><table class="board" id="table-{_e(scenario)}"><thead><tr>{cells}</tr></thead>'
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


def _md_table_html(header: list[str], rows: list[list[str]], cls: str = "summary") -> str:
    """A plain (unsorted) table of text cells."""
    head = "".join(f"<th>{_e(h)}</th>" for h in header)

    def cell(c: str) -> str:
        bold = c.startswith("**") and c.endswith("**") and len(c) > 4
        return f"<td><b>{_e(c[2:-2])}</b></td>" if bold else f"<td>{_e(c)}</td>"

    body = "".join("<tr>" + "".join(cell(c) for c in r) + "</tr>" for r in rows)
    return f'<div class="scroll"><table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


# -------------------------------------------------------------------------- charts
class _Axis:
    """A linear or log axis from data to pixels."""

    def __init__(self, lo: float, hi: float, a: float, b: float, log: bool = False) -> None:
        self.log = log
        if log:
            lo, hi = math.log10(lo), math.log10(hi)
        if hi <= lo:
            lo, hi = lo - 1.0, hi + 1.0
        self.lo, self.hi, self.a, self.b = lo, hi, a, b

    def __call__(self, x: float) -> float:
        v = math.log10(x) if self.log else x
        return self.a + (v - self.lo) / (self.hi - self.lo) * (self.b - self.a)

    def ticks(self) -> list[tuple[float, str]]:
        """Tick positions and labels: decades and their 2 and 5 multiples on a log axis
        (plain numbers, ``0.002``, not ``2x10^-3``), round steps on a linear one."""
        if self.log:
            out = []
            for d in range(math.floor(self.lo), math.ceil(self.hi) + 1):
                for f in (1, 2, 5):
                    v = f * 10.0**d
                    if self.lo - 1e-9 <= math.log10(v) <= self.hi + 1e-9:
                        out.append((v, f"{v:g}"))
            return out
        span = self.hi - self.lo
        step = 10 ** math.floor(math.log10(span / 4)) if span > 0 else 1.0
        for f in (1, 2, 5, 10):
            if span / (step * f) <= 6:
                step *= f
                break
        start = math.ceil(self.lo / step) * step
        out, v = [], start
        while v <= self.hi + 1e-9 * span:
            out.append((v, f"{round(v, 10):g}"))
            v += step
        return out


def _frame(x: _Axis, y: _Axis, xlabel: str, ylabel: str, title: str) -> list[str]:
    parts = [f'<rect x="{_M["l"]}" y="{_M["t"]}" width="{_W - _M["l"] - _M["r"]}" '
             f'height="{_H - _M["t"] - _M["b"]}" fill="none" stroke="#999"/>']  # fmt: skip
    for v, t in x.ticks():
        px = x(v)
        parts.append(f'<line x1="{px:.1f}" x2="{px:.1f}" y1="{_M["t"]}" y2="{_H - _M["b"]}" '
                     f'stroke="#eee"/><text x="{px:.1f}" y="{_H - _M["b"] + 15}" '
                     f'class="tick" text-anchor="middle">{_e(t)}</text>')  # fmt: skip
    parts.append('<g class="yticks">')
    for v, t in y.ticks():
        py = y(v)
        parts.append(f'<line x1="{_M["l"]}" x2="{_W - _M["r"]}" y1="{py:.1f}" y2="{py:.1f}" '
                     f'stroke="#eee"/><text x="{_M["l"] - 5}" y="{py + 4:.1f}" class="tick" '
                     f'text-anchor="end">{_e(t)}</text>')  # fmt: skip
    parts.append("</g>")
    parts.append(f'<text x="{(_M["l"] + _W - _M["r"]) / 2}" y="{_H - 8}" '
                 f'text-anchor="middle">{_e(xlabel)}</text>')  # fmt: skip
    parts.append(f'<text transform="translate(14,{(_M["t"] + _H - _M["b"]) / 2}) rotate(-90)" '
                 f'text-anchor="middle">{_e(ylabel)}</text>')  # fmt: skip
    parts.append(f'<text x="{_M["l"]}" y="18" class="title">{_e(title)}</text>')
    return parts


def _svg(parts: list[str], cls: str = "chart") -> str:
    return (f'<svg class="{cls}" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {_W} {_H}" '
            f'width="{_W}" height="{_H}">{"".join(parts)}</svg>')  # fmt: skip


def cost_chart(board: Leaderboard, scenario: str, colors: dict) -> str:
    """The task cost of every agent, best first, with its 95 % interval (an SVG)."""
    ranked = board.ranked(scenario)
    stats = [_stat(board, s, "cost") for s in ranked]
    values = [v for m, ci in stats for v in ([m] + (list(ci) if ci else [])) if math.isfinite(v)]
    if not values:
        return ""
    log = min(values) > 0  # one rule for every scenario: costs on a log axis
    lo = min(values) / 1.5 if log else 0.0
    x = _Axis(lo, max(values) * 1.1, _M["l"] + 110, _W - _M["r"], log=log)
    band = (_H - _M["t"] - _M["b"]) / max(1, len(ranked))
    parts = []
    for v, t in x.ticks():
        parts.append(f'<line x1="{x(v):.1f}" x2="{x(v):.1f}" y1="{_M["t"]}" y2="{_H - _M["b"]}" '
                     f'stroke="#eee"/><text x="{x(v):.1f}" y="{_H - _M["b"] + 15}" class="tick" '
                     f'text-anchor="middle">{_e(t)}</text>')  # fmt: skip
    for i, (s, (mean, ci)) in enumerate(zip(ranked, stats)):
        cy = _M["t"] + band * (i + 0.5)
        c = colors[s.agent]
        parts.append(f'<g data-agent="{_e(s.agent)}"><text x="{_M["l"] + 105}" y="{cy + 4:.1f}" '
                     f'text-anchor="end" class="tick">{i + 1}. {_e(_short(s.agent))}<title>{_e(s.agent)}'
                     "</title></text>")  # fmt: skip
        if math.isfinite(mean):
            h = min(16.0, band * 0.6)
            parts.append(f'<rect x="{x.a:.1f}" y="{cy - h / 2:.1f}" width="{max(0.5, x(mean) - x.a):.1f}" '
                         f'height="{h:.1f}" fill="{c}" opacity="0.8"><title>{_e(s.agent)}: '
                         f'{_num(mean)}</title></rect>')  # fmt: skip
        if ci is not None:
            a, b = x(max(ci[0], x.lo if not log else 10**x.lo)), x(ci[1])
            parts.append(f'<line x1="{a:.1f}" x2="{b:.1f}" y1="{cy:.1f}" y2="{cy:.1f}" '
                         f'stroke="#000"/><line x1="{a:.1f}" x2="{a:.1f}" y1="{cy - 4:.1f}" '
                         f'y2="{cy + 4:.1f}" stroke="#000"/><line x1="{b:.1f}" x2="{b:.1f}" '
                         f'y1="{cy - 4:.1f}" y2="{cy + 4:.1f}" stroke="#000"/>')  # fmt: skip
        parts.append("</g>")
    parts.append(f'<text x="{_M["l"]}" y="18" class="title">task cost (95 % interval'
                 f'{", log axis" if log else ", linear axis"}); lower is better</text>')  # fmt: skip
    return _svg(parts)


def error_effort_chart(board: Leaderboard, scenario: Any, colors: dict) -> str:
    """Depth MSE against RMS thrust about the trim (log axes) with task-cost contours."""
    ranked = board.ranked(scenario.name)
    pts = [(s, s.means["rms_trim"], s.means["mse_z"], s.ci95["rms_trim"], s.ci95["mse_z"])
           for s in ranked]  # fmt: skip
    pts = [p for p in pts if p[1] > 0 and p[2] > 0 and math.isfinite(p[1] + p[2])]
    if not pts:
        return ""
    xs = [v for p in pts for v in [p[1], *(p[3] or ())] if v > 0]
    ys = [v for p in pts for v in [p[2], *(p[4] or ())] if v > 0]
    x = _Axis(min(xs) / 1.6, max(xs) * 1.6, _M["l"], _W - _M["r"], log=True)
    y = _Axis(min(ys) / 2.0, max(ys) * 2.0, _H - _M["b"], _M["t"], log=True)
    wz, wt, trim = task_cost_weights(scenario)
    parts = _frame(x, y, "RMS of T3 and T4 about the hover trim (N)", "depth MSE (m²)",
                   f"{scenario.label}: error against effort, task-cost contours")  # fmt: skip
    parts.append(f'<clipPath id="clip-{_e(scenario.name)}"><rect x="{_M["l"]}" y="{_M["t"]}" '
                 f'width="{_W - _M["l"] - _M["r"]}" height="{_H - _M["t"] - _M["b"]}"/>'
                 f'</clipPath><g clip-path="url(#clip-{_e(scenario.name)})">')  # fmt: skip
    levels = contour_levels([wz * p[2] + 2 * wt * (p[1] ** 2 + trim**2) for p in pts])
    for c in levels:
        path = []
        n = 80
        for k in range(n + 1):
            xv = 10 ** (x.lo + (x.hi - x.lo) * k / n)
            yv = (c - 2 * wt * (xv**2 + trim**2)) / wz
            if yv <= 0:
                break
            path.append(f"{x(xv):.1f},{y(yv):.1f}")
        if len(path) > 1:
            parts.append(f'<polyline class="contour" points="{" ".join(path)}" fill="none" '
                         f'stroke="#bbb" stroke-dasharray="4 3"/>')  # fmt: skip
            lx, ly = path[min(len(path) - 1, 8)].split(",")
            parts.append(
                f'<text x="{lx}" y="{float(ly) - 3:.1f}" class="contour-label">cost {c:g}</text>'
            )
    parts.append("</g>")
    for rank, (s, xv, yv, xci, yci) in enumerate(pts, start=1):
        c = colors[s.agent]
        g = [f'<g data-agent="{_e(s.agent)}">']
        if xci is not None and xci[0] > 0:
            g.append(f'<line x1="{x(xci[0]):.1f}" x2="{x(xci[1]):.1f}" y1="{y(yv):.1f}" '
                     f'y2="{y(yv):.1f}" stroke="{c}"/>')  # fmt: skip
        if yci is not None and yci[0] > 0:
            g.append(f'<line x1="{x(xv):.1f}" x2="{x(xv):.1f}" y1="{y(yci[0]):.1f}" '
                     f'y2="{y(yci[1]):.1f}" stroke="{c}"/>')  # fmt: skip
        g.append(f'<circle cx="{x(xv):.1f}" cy="{y(yv):.1f}" r="5" fill="{c}" stroke="#000">'
                 f"<title>{rank}. {_e(s.agent)}: MSE z {_num(yv)} m², RMS {_num(xv)} N, "
                 f'cost {_num(s.means["cost"])}</title></circle>')  # fmt: skip
        g.append(
            f'<text x="{x(xv) + 6:.1f}" y="{y(yv) - 6:.1f}" class="tick">{rank}'
            f"<title>{rank}. {_e(s.agent)}</title></text></g>"
        )
        parts += g
    return _svg(parts)


def trace_charts(board: Leaderboard, scenario: Any, colors: dict) -> str:
    """Depth error, pitch and thrust of the first seed against time, one group per agent."""
    traces = [(s.agent, board.traces[(s.agent, scenario.name)]) for s in board.ranked(scenario.name)
              if (s.agent, scenario.name) in board.traces]  # fmt: skip
    if not traces:
        return ""
    panels = (
        (
            "depth error z - z_ref",
            "m",
            lambda tr: [[a - b for a, b in zip(tr.depth, tr.depth_ref)]],
        ),
        ("pitch", "deg", lambda tr: [[math.degrees(p) for p in tr.pitch]] if tr.pitch else []),
        ("thrust, mean of T3 and T4", "N",
         lambda tr: [[0.5 * (a + b) for a, b in zip(tr.thrust_t3, tr.thrust_t4)]]),
    )  # fmt: skip
    out = []
    for title, unit, series in panels:
        # the best-ranked agent drawn last, on top
        data = [(agent, tr.time, series(tr)) for agent, tr in reversed(traces)]
        vals = [v for _, _, ss in data for sv in ss for v in sv if math.isfinite(v)]
        times = [t for _, tt, _ in data for t in tt]
        if not vals:
            continue
        pad = 0.05 * (max(vals) - min(vals)) + 1e-9
        x = _Axis(min(times), max(times), _M["l"], _W - _M["r"])
        y = _Axis(min(vals) - pad, max(vals) + pad, _H - _M["b"], _M["t"])
        parts = _frame(x, y, "time (s)", f"{title.split(' (')[0]} ({unit})",
                       f"{title} ({unit}), seed {board.seeds[0]}")  # fmt: skip
        for agent, tt, ss in data:
            g = [f'<g data-agent="{_e(agent)}" class="series">']
            for sv in ss:
                kept = [(t, v) for t, v in zip(tt, sv) if math.isfinite(v)]
                pts = " ".join(f"{x(t):.1f},{y(v):.1f}" for t, v in kept)
                raw = " ".join(f"{round(v, 6):g}" for _, v in kept)
                g.append(
                    f'<polyline points="{pts}" data-v="{raw}" fill="none" stroke="{colors[agent]}" '
                    f'stroke-width="1.3"><title>{_e(agent)}</title></polyline>'
                )
            g.append("</g>")
            parts += g
        out.append(_svg(parts, "chart trace").replace(
            "<svg ", f'<svg data-y="{_H - _M["b"]} {_M["t"]}" data-x0="{_M["l"]}" '
            f'data-x1="{_W - _M["r"]}" ', 1))  # fmt: skip
    boxes = "".join(
        f'<label><input type="checkbox" class="agent-toggle" data-agent="{_e(a)}" checked>'
        f'<span class="sw" style="background:{colors[a]}"></span>{_e(a)}</label> '
        for a, _ in traces
    )
    return f'<div class="toggles">{boxes}</div><div class="charts">{"".join(out)}</div>'


# ---------------------------------------------------------------------------- page
_CSS = """
body{font-family:system-ui,sans-serif;margin:1em 1.5em;color:#222;max-width:1400px}
h1{font-size:1.4em;margin:.3em 0}h2{margin-top:1.2em;border-bottom:1px solid #ccc;font-size:1.2em}
p{margin:.4em 0}
table.board,table.summary{border-collapse:collapse;font-size:.78em;margin:.4em 0}
table.board th,table.board td,table.summary th,table.summary td{border:1px solid #ddd;padding:2px 4px;text-align:right;white-space:nowrap}
table.board td:nth-child(2),table.board th:nth-child(2),table.summary td:first-child{text-align:left}
table.board th{background:#f3f3f3;cursor:pointer;user-select:none}table.summary th{background:#f3f3f3}
table.board th.asc::after{content:" ▲"}table.board th.desc::after{content:" ▼"}
tr.reference td{background:#f7f7ee;font-style:italic}
table.summary td,table.summary th,table.board th{white-space:normal}table.summary td{max-width:18em}
table.board td.ref{white-space:normal;max-width:12em}table.board td:nth-child(2){max-width:16em;white-space:normal;word-break:break-all}
small{color:#777}.sw{display:inline-block;width:.8em;height:.8em;margin-right:.35em;border:1px solid #555}
.charts{display:flex;flex-wrap:wrap;gap:1em}.tick{font-size:11px}.title{font-size:13px;font-weight:600}
.contour-label{font-size:10px;fill:#999}.toggles label{margin-right:.8em;font-size:.9em;white-space:nowrap}
.hidden{display:none}.scroll{overflow-x:auto}figure{margin:.5em}img{max-width:640px}
details{margin:.4em 0;border:1px solid #ddd;padding:.3em .6em}summary{cursor:pointer;font-weight:600}
.note{font-size:.8em;color:#555}.files a{margin-right:.6em}
"""
_JS = """
document.querySelectorAll('table.board').forEach(function(table){
  table.querySelectorAll('th').forEach(function(th){
    th.addEventListener('click',function(){
      var col=+th.dataset.col, asc=!th.classList.contains('asc');
      table.querySelectorAll('th').forEach(function(h){h.classList.remove('asc','desc');});
      th.classList.add(asc?'asc':'desc');
      var body=table.tBodies[0], rows=Array.prototype.slice.call(body.rows);
      var refs=rows.filter(function(r){return r.classList.contains('reference');});
      rows=rows.filter(function(r){return !r.classList.contains('reference');});
      rows.sort(function(a,b){
        var x=a.cells[col].dataset.v, y=b.cells[col].dataset.v, nx=parseFloat(x), ny=parseFloat(y);
        var r=(isNaN(nx)||isNaN(ny))?String(x).localeCompare(String(y)):nx-ny;
        return asc?r:-r;
      });
      refs.concat(rows).forEach(function(r){body.appendChild(r);});
    });
  });
});
function niceStep(span){
  var step=Math.pow(10,Math.floor(Math.log10(span/4)));
  var fs=[1,2,5,10];for(var i=0;i<fs.length;i++){if(span/(step*fs[i])<=6){return step*fs[i];}}
  return step*10;
}
function rescale(svg){
  var lines=Array.prototype.slice.call(svg.querySelectorAll('g.series:not(.hidden) polyline'));
  var lo=Infinity,hi=-Infinity;
  lines.forEach(function(l){l.dataset.v.split(' ').forEach(function(t){var v=+t;if(v<lo){lo=v;}if(v>hi){hi=v;}});});
  if(!isFinite(lo)){return;}
  var pad=0.05*(hi-lo)+1e-9;lo-=pad;hi+=pad;
  var py=svg.dataset.y.split(' ').map(Number);
  var f=function(v){return py[0]+(v-lo)/(hi-lo)*(py[1]-py[0]);};
  lines.forEach(function(l){
    var vs=l.dataset.v.split(' '), pts=l.getAttribute('points').split(' ');
    l.setAttribute('points',pts.map(function(p,i){return p.split(',')[0]+','+f(+vs[i]).toFixed(1);}).join(' '));
  });
  var g=svg.querySelector('g.yticks');if(!g){return;}
  var ns=svg.namespaceURI, x0=+svg.dataset.x0, x1=+svg.dataset.x1;
  while(g.firstChild){g.removeChild(g.firstChild);}
  var step=niceStep(hi-lo);
  for(var v=Math.ceil(lo/step)*step;v<=hi;v+=step){
    var y=f(v), ln=document.createElementNS(ns,'line'), tx=document.createElementNS(ns,'text');
    ln.setAttribute('x1',x0);ln.setAttribute('x2',x1);ln.setAttribute('y1',y);ln.setAttribute('y2',y);
    ln.setAttribute('stroke','#eee');tx.setAttribute('x',x0-5);tx.setAttribute('y',y+4);
    tx.setAttribute('class','tick');tx.setAttribute('text-anchor','end');
    tx.textContent=String(+v.toPrecision(6));g.appendChild(ln);g.appendChild(tx);
  }
}
document.querySelectorAll('input.agent-toggle').forEach(function(box){
  box.addEventListener('change',function(){
    var section=box.closest('section');
    section.querySelectorAll('g.series').forEach(function(g){
      if(g.dataset.agent===box.dataset.agent){g.classList.toggle('hidden',!box.checked);}
    });
    section.querySelectorAll('svg.trace').forEach(rescale);
  });
});
"""


def _head_html(board: Leaderboard) -> list[str]:
    """The story first: the summary table, the verdict, your agents and the aggregates."""
    from rov_gym.eval.aggregates import aggregates_markdown
    from rov_gym.eval.tables import cost_summary_table, excess_summary_table
    from rov_gym.eval.verdict import (
        DIRECTION,
        RATIO,
        VERDICT_HEADER,
        YOURS_HEADER,
        seeds_note,
        training_ranges,
        verdict_cells,
        verdict_rows,
        yours_lines,
    )

    out = []
    for title, md in (("Task cost by scenario", cost_summary_table(board)),
                      ("Excess over the oracle bound by scenario", excess_summary_table(board))):  # fmt: skip
        if md:
            out += [f'<h2 id="{_e(title.split()[0].lower())}">{_e(title)}</h2>', _from_md(md)]
    rows = verdict_rows(board)
    ranges = training_ranges(board)
    both = any(r["best_classical"] and r["best_learned"] for r in rows)
    yours = yours_lines(rows)
    if both or yours:
        out.append('<section id="verdict"><h2>Verdict</h2>')
        if both:
            out.append(_md_table_html(VERDICT_HEADER, [verdict_cells(r, ranges) for r in rows]))
        else:
            out.append("<p>No learned agent and classical agent were both scored: your agents "
                       "against the best of each side that was.</p>")  # fmt: skip
        if yours:
            out += ['<h3 id="yours">Your agents</h3>', _md_table_html(YOURS_HEADER, yours)]
        out += [f'<p class="note">{_e(seeds_note(rows))} {_e(RATIO)}; {_e(DIRECTION)}.</p>',
                "</section>"]  # fmt: skip
    from rov_gym.eval.tables import markdown_table

    agg = aggregates_markdown(board, markdown_table)
    if agg:
        table, _, note = agg.partition("\n\n")
        out += ['<h2 id="aggregates">Aggregates across scenarios</h2>', _from_md(table),
                f'<p class="note">{_e(note)}</p>']  # fmt: skip
    return out


def _from_md(md: str) -> str:
    """A Markdown table (``rov_gym.eval.tables.markdown_table``) as an HTML table."""
    lines = [ln for ln in md.strip().splitlines() if ln.startswith("|")]
    split = lambda ln: [c.strip().strip("`") for c in ln.strip().strip("|").split("|")]  # noqa: E731
    return _md_table_html(split(lines[0]), [split(ln) for ln in lines[2:]])


def _profile_and_families(board: Leaderboard, out_dir: Path) -> list[str]:
    from rov_gym.eval.tables import markdown_table
    from rov_gym.eval.verdict import _ranges_lines, family_markdown, training_ranges

    out = []
    figs = [n for n in ("performance_profile.png", "performance_profile_normalized.png")
            if (out_dir / n).is_file()]  # fmt: skip
    if figs:
        out.append('<h2 id="profile">Performance profile</h2><div class="charts">'
                   + "".join(f'<figure><img src="{n}" alt="{n}"><figcaption>{n}</figcaption>'
                             "</figure>" for n in figs) + "</div>")  # fmt: skip
    fam = family_markdown(board, markdown_table)
    ranges = training_ranges(board)
    if fam or ranges:
        out.append('<h2 id="families">Families and training distributions</h2>')
        if fam:
            out.append(_from_md(fam))
        if ranges:
            out.append("<ul>" + "".join(f"<li>{_e(x[2:])}</li>" for x in _ranges_lines(ranges))
                       + "</ul>")  # fmt: skip
    return out


def render_page(board: Leaderboard, out_dir: Path, gifs: dict | None = None) -> str:
    """The page's HTML: the summary, the verdict and the aggregates first, then the
    performance profiles and the families with their training distributions, then each
    scenario folded in a ``<details>``; every file of ``out_dir`` linked, relative to it,
    and the ``gifs`` (:func:`gif_links`) shown."""
    from rov_gym.eval.tables import INTERVALS, RANKING, seeds_text

    colors = agent_colors([s.agent for sc in board.scenarios for s in board.ranked(sc.name)])
    files = sorted((p.name + ("/" if p.is_dir() else "")) for p in out_dir.iterdir()
                   if p.name != PAGE and not p.name.startswith("."))  # fmt: skip
    links = [f'<a href="{_e(n)}">{_e(n)}</a>' for n in files]
    body = [
        "<h1>PoseiBoT-Depth-v0 leaderboard</h1>",
        f"<p>Suite <code>{_e(board.suite)}</code>: "
        f"{_e(', '.join(sc.label for sc in board.scenarios))}; seeds {_e(seeds_text(board.seeds))} "
        f"({len(board.seeds)} episodes per agent and scenario).</p>",
        *_head_html(board),
        *_profile_and_families(board, out_dir),
        '<h2 id="scenarios">Scenarios</h2>',
        f'<p class="note">Agents {_e(RANKING)}. {_e(INTERVALS)}.</p>',
    ]
    shown = {"performance_profile.png", "performance_profile_normalized.png"}
    for sc in board.scenarios:
        sec = [f'<section id="scenario-{_e(sc.name)}"><details><summary>{_e(sc.label)}: '
               f"{len(board.ranked(sc.name))} agents</summary>",
               f"<p>{_e(sc.description)}</p>", _table(board, sc.name, colors)]  # fmt: skip
        charts = [cost_chart(board, sc.name, colors), error_effort_chart(board, sc, colors)]
        sec.append(f'<div class="charts">{"".join(c for c in charts if c)}</div>')
        traces = trace_charts(board, sc, colors)
        if traces:
            sec += [f"<h3>First seed ({board.seeds[0]}): the error from the reference</h3>", traces]
        figs = []
        for name in (f"depth_{sc.name}.png", f"error_effort_{sc.name}.png"):
            if (out_dir / name).is_file():
                shown.add(name)
                figs.append(f'<figure><img src="{_e(quote(name))}" alt="{_e(name)}"><figcaption>'
                            f"{_e(name)}</figcaption></figure>")  # fmt: skip
        for name, href in (gifs or {}).get(sc.name, []):
            figs.append(f'<figure><img src="{_e(quote(href))}" alt="{_e(name)}"><figcaption>'
                        f"{_e(name)} (--video)</figcaption></figure>")  # fmt: skip
        if figs:
            sec.append(f'<details><summary>PNG plots</summary><div class="charts">{"".join(figs)}'
                       "</div></details>")  # fmt: skip
        sec.append("</details></section>")
        body += sec
    if board.not_scored or board.failures:
        body.append("<h2>Not scored and failed</h2><ul>")
        body += [f"<li>{_e(n)}: {_e(w)}</li>" for n, w in board.not_scored.items()]
        body += [f"<li>{_e(m)}</li>" for m in board.failures]
        body.append("</ul>")
    body.append(
        f'<h2 id="files">Files</h2><p class="files">{" ".join(links) if links else "none"}</p>'
    )
    return (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>rov-gym leaderboard: {_e(board.suite)}</title><style>{_CSS}</style></head>"
        f"<body>{''.join(body)}<script>{_JS}</script></body></html>\n"
    )


def gif_links(video_now: Path, video_final: Path, out_final: Path, scenarios: Sequence) -> dict:
    """Per scenario, ``(name, href)`` of the GIFs written into ``video_now`` (where they are
    being written), the href relative from ``out_final`` to ``video_final`` (where both
    folders will be once renamed into place)."""
    out: dict = {}
    for sc in scenarios:
        folder = Path(video_now) / sc.name
        if folder.is_dir():
            rel = Path(os.path.relpath(Path(video_final) / sc.name, out_final)).as_posix()
            out[sc.name] = [(g.stem, f"{rel}/{g.name}") for g in sorted(folder.glob("*.gif"))]
    return out


def write_html(board: Leaderboard, out_dir: str | os.PathLike, gifs: dict | None = None) -> Path:
    """Write ``index.html`` into ``out_dir`` (atomically) and return its path; ``gifs`` as
    :func:`gif_links` gives them (``--video``)."""
    out = Path(out_dir)
    path = out / PAGE
    atomic_write_text(path, render_page(board, out, gifs or {}))
    return path
