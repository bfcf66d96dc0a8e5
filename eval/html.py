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
def _table(board: Leaderboard, scenario: str, colors: dict) -> str:
    head = ["rank", "agent"] + [
        f"{t} ({u})" if u else t for _, t, u in TABLE_COLUMNS
    ] + ["early"]  # fmt: skip
    cells = "".join(
        f'<th data-col="{i}" title="click to sort">{_e(h)}</th>' for i, h in enumerate(head)
    )
    rows = []
    for rank, s in enumerate(board.ranked(scenario), start=1):
        fam = board.family(s.agent, s.scenario)
        label = s.agent if fam is None else f"{s.agent} ×{fam['runs']} runs"
        tds = [f'<td data-v="{rank}">{rank}</td>',
               f'<td data-v="{_e(s.agent)}"><span class="sw" style="background:'
               f'{colors[s.agent]}"></span>{_e(label)}</td>']  # fmt: skip
        for m, _, _ in TABLE_COLUMNS:
            mean, ci = _stat(board, s, m)
            scale = 100.0 if m == "saturation" else 1.0
            text = _num(mean * scale)
            if ci is not None:
                text += f"<br><small>[{_num(ci[0] * scale, 3)}, {_num(ci[1] * scale, 3)}]</small>"
            v = mean if mean is not None and math.isfinite(mean) else ""
            tds.append(f'<td data-v="{v!r}">{text}</td>')
        tds.append(f'<td data-v="{s.early_terminations}">{s.early_terminations}/{s.episodes}</td>')
        rows.append(f'<tr data-agent="{_e(s.agent)}">{"".join(tds)}</tr>')
    return (
        f'<div class="scroll"><table class="board" id="table-{_e(scenario)}"><thead><tr>{cells}</tr></thead>'
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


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
    for v, t in y.ticks():
        py = y(v)
        parts.append(f'<line x1="{_M["l"]}" x2="{_W - _M["r"]}" y1="{py:.1f}" y2="{py:.1f}" '
                     f'stroke="#eee"/><text x="{_M["l"] - 5}" y="{py + 4:.1f}" class="tick" '
                     f'text-anchor="end">{_e(t)}</text>')  # fmt: skip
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
    log = min(values) > 0 and max(values) / min(values) > 20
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
                 f'{", log axis" if log else ""}); lower is better</text>')  # fmt: skip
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
            f'<text x="{x(xv) + 7:.1f}" y="{y(yv) - 6 + 13 * ((rank - 1) % 3):.1f}" class="tick">{rank}. '
            f"{_e(_short(s.agent))}</text></g>"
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
        ("thrust T3 (solid), T4 (dashed)", "N", lambda tr: [tr.thrust_t3, tr.thrust_t4]),
    )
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
            for k, sv in enumerate(ss):
                pts = " ".join(f"{x(t):.1f},{y(v):.1f}" for t, v in zip(tt, sv) if math.isfinite(v))
                dash = ' stroke-dasharray="5 3"' if k else ""
                g.append(
                    f'<polyline points="{pts}" fill="none" stroke="{colors[agent]}" '
                    f'stroke-width="1.3"{dash}><title>{_e(agent)}</title></polyline>'
                )
            g.append("</g>")
            parts += g
        out.append(_svg(parts))
    boxes = "".join(
        f'<label><input type="checkbox" class="agent-toggle" data-agent="{_e(a)}" checked>'
        f'<span class="sw" style="background:{colors[a]}"></span>{_e(a)}</label> '
        for a, _ in traces
    )
    return f'<div class="toggles">{boxes}</div><div class="charts">{"".join(out)}</div>'


# ---------------------------------------------------------------------------- page
_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;max-width:1400px}
h1{font-size:1.5em}h2{margin-top:2em;border-bottom:1px solid #ccc}
table.board{border-collapse:collapse;font-size:.85em;margin:.5em 0}
table.board th,table.board td{border:1px solid #ddd;padding:3px 6px;text-align:right;white-space:nowrap}
table.board td:nth-child(2),table.board th:nth-child(2){text-align:left}
table.board th{background:#f3f3f3;cursor:pointer;user-select:none}
table.board th.asc::after{content:" ▲"}table.board th.desc::after{content:" ▼"}
small{color:#777}.sw{display:inline-block;width:.8em;height:.8em;margin-right:.35em;border:1px solid #555}
.charts{display:flex;flex-wrap:wrap;gap:1em}.tick{font-size:11px}.title{font-size:13px;font-weight:600}
.contour-label{font-size:10px;fill:#999}.toggles label{margin-right:.8em;font-size:.9em;white-space:nowrap}
.hidden{display:none}.scroll{overflow-x:auto}figure{margin:.5em}img{max-width:640px}
"""
_JS = """
document.querySelectorAll('table.board').forEach(function(table){
  table.querySelectorAll('th').forEach(function(th){
    th.addEventListener('click',function(){
      var col=+th.dataset.col, asc=!th.classList.contains('asc');
      table.querySelectorAll('th').forEach(function(h){h.classList.remove('asc','desc');});
      th.classList.add(asc?'asc':'desc');
      var body=table.tBodies[0], rows=Array.prototype.slice.call(body.rows);
      rows.sort(function(a,b){
        var x=a.cells[col].dataset.v, y=b.cells[col].dataset.v, nx=parseFloat(x), ny=parseFloat(y);
        var r=(isNaN(nx)||isNaN(ny))?String(x).localeCompare(String(y)):nx-ny;
        return asc?r:-r;
      });
      rows.forEach(function(r){body.appendChild(r);});
    });
  });
});
document.querySelectorAll('input.agent-toggle').forEach(function(box){
  box.addEventListener('change',function(){
    var section=box.closest('section');
    section.querySelectorAll('g.series').forEach(function(g){
      if(g.dataset.agent===box.dataset.agent){g.classList.toggle('hidden',!box.checked);}
    });
  });
});
"""


def render_page(board: Leaderboard, out_dir: Path, gifs: dict | None = None) -> str:
    """The page's HTML: the files of ``out_dir`` that exist are linked, relative to it, and
    the ``gifs`` (:func:`gif_links`) shown."""
    from rov_gym.eval.report import INTERVALS, RANKING, seeds_text

    colors = agent_colors([s.agent for sc in board.scenarios for s in board.ranked(sc.name)])
    links = [f'<a href="{n}">{n}</a>' for n in ("leaderboard.md", "leaderboard.csv",
             "leaderboard.json") if (out_dir / n).is_file()]  # fmt: skip
    body = [
        "<h1>PoseiBoT-Depth-v0 leaderboard</h1>",
        f"<p>Suite <code>{_e(board.suite)}</code>: "
        f"{_e(', '.join(sc.label for sc in board.scenarios))}; seeds {_e(seeds_text(board.seeds))} "
        f"({len(board.seeds)} episodes per agent and scenario). Agents {_e(RANKING)}. "
        f"{_e(INTERVALS)}.</p>",
        f"<p>Files: {' · '.join(links) if links else 'none'}</p>",
    ]
    for sc in board.scenarios:
        sec = [f'<section id="scenario-{_e(sc.name)}"><h2>{_e(sc.label)}</h2>',
               f"<p>{_e(sc.description)}</p>", _table(board, sc.name, colors)]  # fmt: skip
        charts = [cost_chart(board, sc.name, colors), error_effort_chart(board, sc, colors)]
        sec.append(f'<div class="charts">{"".join(c for c in charts if c)}</div>')
        traces = trace_charts(board, sc, colors)
        if traces:
            sec += [f"<h3>First seed ({board.seeds[0]}): the error from the reference</h3>", traces]
        figs = []
        for name in (f"depth_{sc.name}.png", f"error_effort_{sc.name}.png"):
            if (out_dir / name).is_file():
                figs.append(f'<figure><img src="{_e(quote(name))}" alt="{_e(name)}"><figcaption>'
                            f"{_e(name)}</figcaption></figure>")  # fmt: skip
        for name, href in (gifs or {}).get(sc.name, []):
            figs.append(f'<figure><img src="{_e(quote(href))}" alt="{_e(name)}"><figcaption>'
                        f"{_e(name)} (--video)</figcaption></figure>")  # fmt: skip
        if figs:
            sec.append(f'<h3>Figures</h3><div class="charts">{"".join(figs)}</div>')
        sec.append("</section>")
        body += sec
    if board.not_scored or board.failures:
        body.append("<h2>Not scored and failed</h2><ul>")
        body += [f"<li>{_e(n)}: {_e(w)}</li>" for n, w in board.not_scored.items()]
        body += [f"<li>{_e(m)}</li>" for m in board.failures]
        body.append("</ul>")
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
