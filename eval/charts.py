"""The page's charts: inline SVG drawn from the results, and the script that redraws them.

Per scenario (:func:`rov_gym.eval.html.render_page` places them):

- :func:`cost_chart`: the task cost of every agent with its 95 % interval (a family: its
  IQM over runs), on a log axis;
- :func:`error_effort_chart`: the error-effort plane (depth MSE against the RMS thrust
  about the hover trim, log axes, intervals) with contours of the task cost's depth and
  thrust terms, ``depth_weight * MSE_z + 2 * thrust_weight * (RMS_trim^2 + T_0^2)`` (the
  cost of an agent whose pitch stays level and whose thrust deviates about the trim
  ``T_0`` with zero mean), each point labelled with its rank;
- :func:`trace_charts`: the first seed's depth error ``z - z_ref``, pitch and the thrust
  of each thruster (T3 aft and T4 fore, two panels on one y axis) against time.

:func:`agent_toggles` gives a check box per agent: unticked, the agent leaves every chart
of its scenario and each axis rescales to the agents left (the script is
:mod:`rov_gym.eval.chart_script`; the data attributes it reads are listed there).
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
        (plain numbers, ``0.002``, not ``2x10^-3``; where those are fewer than three, the
        round steps of a linear axis over the same range), round steps on a linear one."""
        if not self.log:
            return _round_steps(self.lo, self.hi)
        out = []
        for d in range(math.floor(self.lo), math.ceil(self.hi) + 1):
            for f in (1, 2, 5):
                v = f * 10.0**d
                if self.lo - 1e-9 <= math.log10(v) <= self.hi + 1e-9:
                    out.append((v, f"{v:g}"))
        return out if len(out) >= 3 else _round_steps(10**self.lo, 10**self.hi)


def _round_steps(lo: float, hi: float) -> list[tuple[float, str]]:
    """Ticks at the multiples of a round step (1, 2 or 5 times a power of ten) in
    ``[lo, hi]``, at most about six."""
    span = hi - lo
    step = 10 ** math.floor(math.log10(span / 4)) if span > 0 else 1.0
    for f in (1, 2, 5, 10):
        if span / (step * f) <= 6:
            step *= f
            break
    out, v = [], math.ceil(lo / step) * step
    while v <= hi + 1e-9 * span:
        out.append((v, f"{round(v, 10):g}"))
        v += step
    return out


def _ticks(axis: _Axis, which: str) -> str:
    """The tick marks and labels of ``axis`` in a ``g.xticks`` or ``g.yticks`` group (the
    script redraws them there)."""
    parts = [f'<g class="{which}ticks">']
    for v, t in axis.ticks():
        p = axis(v)
        if which == "x":
            parts.append(f'<line x1="{p:.1f}" x2="{p:.1f}" y1="{_M["t"]}" y2="{_H - _M["b"]}" '
                         f'stroke="#eee"/><text x="{p:.1f}" y="{_H - _M["b"] + 15}" '
                         f'class="tick" text-anchor="middle">{_e(t)}</text>')  # fmt: skip
        else:
            parts.append(f'<line x1="{_M["l"]}" x2="{_W - _M["r"]}" y1="{p:.1f}" y2="{p:.1f}" '
                         f'stroke="#eee"/><text x="{_M["l"] - 5}" y="{p + 4:.1f}" class="tick" '
                         f'text-anchor="end">{_e(t)}</text>')  # fmt: skip
    return "".join(parts) + "</g>"


def _frame(x: _Axis, y: _Axis, xlabel: str, ylabel: str, title: str) -> list[str]:
    parts = [f'<rect x="{_M["l"]}" y="{_M["t"]}" width="{_W - _M["l"] - _M["r"]}" '
             f'height="{_H - _M["t"] - _M["b"]}" fill="none" stroke="#999"/>',
             _ticks(x, "x"), _ticks(y, "y")]  # fmt: skip
    parts.append(f'<text x="{(_M["l"] + _W - _M["r"]) / 2}" y="{_H - 8}" '
                 f'text-anchor="middle">{_e(xlabel)}</text>')  # fmt: skip
    parts.append(f'<text transform="translate(14,{(_M["t"] + _H - _M["b"]) / 2}) rotate(-90)" '
                 f'text-anchor="middle">{_e(ylabel)}</text>')  # fmt: skip
    parts.append(f'<text x="{_M["l"]}" y="18" class="title">{_e(title)}</text>')
    return parts


def _domain(axis: _Axis) -> str:
    lo, hi = (10**axis.lo, 10**axis.hi) if axis.log else (axis.lo, axis.hi)
    return f"{lo!r} {hi!r}"


def _svg(parts: list[str], cls: str = "chart", data: dict | None = None) -> str:
    """An SVG chart of class ``cls``; ``data`` as its ``data-*`` attributes, beside the plot
    area's (``data-left`` ... ``data-bottom``, what :mod:`rov_gym.eval.chart_script` reads)."""
    attrs = {"left": _M["l"], "right": _W - _M["r"], "top": _M["t"], "bottom": _H - _M["b"]}
    attrs |= data or {}
    extra = "".join(f' data-{k}="{_e(v)}"' for k, v in attrs.items())
    return (f'<svg class="{cls}"{extra} xmlns="http://www.w3.org/2000/svg" '
            f'viewBox="0 0 {_W} {_H}" width="{_W}" height="{_H}">{"".join(parts)}</svg>')  # fmt: skip


def _values(*xs: Any) -> str:
    """Numbers as a ``data-v``-style attribute: ``repr`` of each, space-separated."""
    return " ".join(repr(float(v)) for v in xs)


def cost_chart(board: Leaderboard, scenario: str, colors: dict) -> str:
    """The task cost of every agent, best first, with its 95 % interval (an SVG); unticking
    an agent removes its bar and rescales the axis to the others
    (:mod:`rov_gym.eval.chart_script`)."""
    ranked = board.ranked(scenario)
    stats = [_stat(board, s, "cost") for s in ranked]
    values = [v for m, ci in stats for v in ([m] + (list(ci) if ci else [])) if math.isfinite(v)]
    if not values:
        return ""
    log = min(values) > 0  # one rule for every scenario: costs on a log axis
    lo = min(values) / 1.5 if log else 0.0
    x = _Axis(lo, max(values) * 1.1, _M["l"] + 110, _W - _M["r"], log=log)
    band = (_H - _M["t"] - _M["b"]) / max(1, len(ranked))
    parts = [_ticks(x, "x")]
    for i, (s, (mean, ci)) in enumerate(zip(ranked, stats)):
        cy = _M["t"] + band * (i + 0.5)
        c = colors[s.agent]
        data = _values(mean, *(ci or ()))
        parts.append(f'<g class="bar" data-agent="{_e(s.agent)}" data-v="{data}"><text '
                     f'x="{_M["l"] + 105}" y="{cy + 4:.1f}" text-anchor="end" class="tick">'
                     f"{i + 1}. {_e(_short(s.agent))}<title>{_e(s.agent)}</title></text>")  # fmt: skip
        if math.isfinite(mean):
            h = min(16.0, band * 0.6)
            parts.append(f'<rect x="{x.a:.1f}" y="{cy - h / 2:.1f}" width="{max(0.5, x(mean) - x.a):.1f}" '
                         f'height="{h:.1f}" fill="{c}" opacity="0.8"><title>{_e(s.agent)}: '
                         f'{_num(mean)}</title></rect>')  # fmt: skip
        if ci is not None:
            a, b = x(max(ci[0], x.lo if not log else 10**x.lo)), x(ci[1])
            parts.append(f'<line class="ci" x1="{a:.1f}" x2="{b:.1f}" y1="{cy:.1f}" y2="{cy:.1f}" '
                         f'stroke="#000"/><line class="ci-lo" x1="{a:.1f}" x2="{a:.1f}" '
                         f'y1="{cy - 4:.1f}" y2="{cy + 4:.1f}" stroke="#000"/><line class="ci-hi" '
                         f'x1="{b:.1f}" x2="{b:.1f}" y1="{cy - 4:.1f}" y2="{cy + 4:.1f}" '
                         'stroke="#000"/>')  # fmt: skip
        parts.append("</g>")
    parts.append(f'<text x="{_M["l"]}" y="18" class="title">task cost (95 % interval'
                 f'{", log axis" if log else ", linear axis"}); lower is better</text>')  # fmt: skip
    return _svg(parts, "chart cost", {"log": int(log), "xa": x.a, "domain": _domain(x)})


def error_effort_chart(board: Leaderboard, scenario: Any, colors: dict) -> str:
    """Depth MSE against RMS thrust about the trim (log axes) with task-cost contours;
    unticking an agent removes its point and rescales both axes and the contours to the
    others (:mod:`rov_gym.eval.chart_script`)."""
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
    for i, c in enumerate(levels):
        path = []
        n = 80
        for k in range(n + 1):
            xv = 10 ** (x.lo + (x.hi - x.lo) * k / n)
            yv = (c - 2 * wt * (xv**2 + trim**2)) / wz
            if yv <= 0:
                break
            path.append(f"{x(xv):.1f},{y(yv):.1f}")
        hidden = "" if len(path) > 1 else " hidden"  # shown when the axes change
        lx, ly = path[min(len(path) - 1, 8)].split(",") if path else ("0", "3")
        parts.append(f'<polyline class="contour{hidden}" data-c="{c!r}" data-i="{i}" '
                     f'points="{" ".join(path)}" fill="none" stroke="#bbb" '
                     f'stroke-dasharray="4 3"/><text x="{lx}" y="{float(ly) - 3:.1f}" '
                     f'class="contour-label{hidden}" data-i="{i}">cost {c:g}</text>')  # fmt: skip
    parts.append("</g>")
    for rank, (s, xv, yv, xci, yci) in enumerate(pts, start=1):
        c = colors[s.agent]
        ci_x = _values(*xci) if xci is not None and xci[0] > 0 else ""
        ci_y = _values(*yci) if yci is not None and yci[0] > 0 else ""
        g = [f'<g class="point" data-agent="{_e(s.agent)}" data-x="{xv!r}" data-y="{yv!r}" '
             f'data-xci="{ci_x}" data-yci="{ci_y}">']  # fmt: skip
        if ci_x:
            g.append(f'<line class="xci" x1="{x(xci[0]):.1f}" x2="{x(xci[1]):.1f}" '
                     f'y1="{y(yv):.1f}" y2="{y(yv):.1f}" stroke="{c}"/>')  # fmt: skip
        if ci_y:
            g.append(f'<line class="yci" x1="{x(xv):.1f}" x2="{x(xv):.1f}" '
                     f'y1="{y(yci[0]):.1f}" y2="{y(yci[1]):.1f}" stroke="{c}"/>')  # fmt: skip
        g.append(f'<circle cx="{x(xv):.1f}" cy="{y(yv):.1f}" r="5" fill="{c}" stroke="#000">'
                 f"<title>{rank}. {_e(s.agent)}: MSE z {_num(yv)} m², RMS {_num(xv)} N, "
                 f'cost {_num(s.means["cost"])}</title></circle>')  # fmt: skip
        g.append(
            f'<text x="{x(xv) + 6:.1f}" y="{y(yv) - 6:.1f}" class="tick">{rank}'
            f"<title>{rank}. {_e(s.agent)}</title></text></g>"
        )
        parts += g
    return _svg(parts, "chart effort", {"wz": repr(wz), "wt": repr(wt), "trim": repr(trim),
                                        "domain": _domain(x), "ydomain": _domain(y)})  # fmt: skip


#: The trace panels: (title, unit, the series of a trace, the y axis it shares).
TRACE_PANELS = (
    ("depth error z - z_ref", "m", lambda tr: [a - b for a, b in zip(tr.depth, tr.depth_ref)], ""),
    ("pitch", "deg", lambda tr: [math.degrees(p) for p in tr.pitch] if tr.pitch else [], ""),
    ("thrust T3 (aft)", "N", lambda tr: list(tr.thrust_t3), "thrust"),
    ("thrust T4 (fore)", "N", lambda tr: list(tr.thrust_t4), "thrust"),
)


def trace_charts(board: Leaderboard, scenario: Any, colors: dict) -> str:
    """Depth error, pitch and each thruster's thrust (T3 and T4 in two panels on one y
    axis) of the first seed against time, one line per agent; the check boxes
    (:func:`agent_toggles`) hide an agent's lines and the y axes rescale to the others."""
    traces = [(s.agent, board.traces[(s.agent, scenario.name)]) for s in board.ranked(scenario.name)
              if (s.agent, scenario.name) in board.traces]  # fmt: skip
    if not traces:
        return ""
    shared: dict[str, list[float]] = {}
    for _, _, series, share in TRACE_PANELS:
        if share:
            got = [v for _, tr in traces for v in series(tr) if math.isfinite(v)]
            shared[share] = shared.get(share, []) + got
    out = []
    for title, unit, series, share in TRACE_PANELS:
        # the best-ranked agent drawn last, on top
        data = [(agent, tr.time, series(tr)) for agent, tr in reversed(traces)]
        vals = shared.get(share) or [v for _, _, sv in data for v in sv if math.isfinite(v)]
        times = [t for _, tt, _ in data for t in tt]
        if not vals:
            continue
        pad = 0.05 * (max(vals) - min(vals)) + 1e-9
        x = _Axis(min(times), max(times), _M["l"], _W - _M["r"])
        y = _Axis(min(vals) - pad, max(vals) + pad, _H - _M["b"], _M["t"])
        parts = _frame(x, y, "time (s)", f"{title.split(' (')[0]} ({unit})",
                       f"{title} ({unit}), seed {board.seeds[0]}")  # fmt: skip
        for agent, tt, sv in data:
            kept = [(t, v) for t, v in zip(tt, sv) if math.isfinite(v)]
            pts = " ".join(f"{x(t):.1f},{y(v):.1f}" for t, v in kept)
            raw = " ".join(f"{round(v, 6):g}" for _, v in kept)
            parts.append(f'<g data-agent="{_e(agent)}" class="series"><polyline points="{pts}" '
                         f'data-v="{raw}" fill="none" stroke="{colors[agent]}" '
                         f'stroke-width="1.3"><title>{_e(agent)}</title></polyline></g>')  # fmt: skip
        out.append(_svg(parts, "chart trace", {"share": share} if share else None))
    return f'<div class="charts">{"".join(out)}</div>'


def agent_toggles(agents: list[str], colors: dict) -> str:
    """One check box per agent: unticked, the agent leaves every chart of its scenario and
    the axes rescale to the others (:mod:`rov_gym.eval.chart_script`)."""
    boxes = "".join(
        f'<label><input type="checkbox" class="agent-toggle" data-agent="{_e(a)}" checked>'
        f'<span class="sw" style="background:{colors[a]}"></span>{_e(a)}</label> '
        for a in agents
    )
    return f'<div class="toggles">Agents in the charts: {boxes}</div>'
