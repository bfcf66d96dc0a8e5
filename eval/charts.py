"""The page's charts: inline SVG drawn from the results, and the script that redraws them.

Per scenario (:func:`rov_gym.eval.html.render_page` places them):

- :func:`cost_chart`: the task cost of every agent with its 95 % interval (a family: its
  IQM over runs), on a log axis;
- :func:`error_effort_chart`: the error-effort plane (depth MSE against the RMS thrust
  about the hover trim, log axes, intervals) with contours of the task cost's depth and
  thrust terms, ``depth_weight * MSE_z + 2 * thrust_weight * (RMS_trim^2 + T_0^2)`` (the
  cost of an agent whose pitch stays level and whose thrust deviates about the trim
  ``T_0`` with zero mean), each point labelled with its rank;
- :func:`trace_charts`: the first seed's depth error ``z - z_ref``, pitch and T3/T4
  thrust against time, an agent shown or hidden by its check box.

:data:`CHART_JS` is the page's script for them: an agent's check box hides its traces and
the trace axes rescale to the agents left.
"""

from __future__ import annotations

import html
import math
from typing import Any

from rov_gym.eval.plots import contour_levels, task_cost_weights
from rov_gym.eval.runner import Leaderboard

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


#: The charts' script: the check boxes and the rescaling of the trace axes.
CHART_JS = """\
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
