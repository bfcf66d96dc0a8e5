"""``index.html``: the leaderboard as one page to browse, offline, from the file system.

The page is self-contained: inline CSS, a few lines of inline JavaScript and inline SVG
charts (no network, no server, no library). It opens with the story: the task cost and
the excess by scenario, the verdict and the aggregates, then the performance profiles and
the families with their training distributions; then each scenario, folded:

- the ranked table, sortable by any column (click a header; click again to reverse);
- the charts of :mod:`rov_gym.eval.charts`: the task cost, the error-effort plane and the
  first seed's traces, an agent shown or hidden by its check box;
- the PNG plots and the GIFs of ``--video`` when they were written (relative links to
  files that exist); and at the end links to every file of the folder.

Each agent keeps one colour everywhere (:mod:`rov_gym.eval.colors`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from rov_gym.atomic import atomic_write_text
from rov_gym.eval.chart_script import CHART_JS
from rov_gym.eval.charts import (
    _e,
    _num,
    _stat,
    agent_toggles,
    cost_chart,
    error_effort_chart,
    trace_charts,
)
from rov_gym.eval.colors import agent_colors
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
_TABLE_JS = """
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
"""
_JS = _TABLE_JS + CHART_JS


def _head_html(board: Leaderboard) -> list[str]:
    """The story first: the summary table, the verdict, your agents and the aggregates."""
    from rov_gym.eval.aggregates import aggregates_markdown
    from rov_gym.eval.tables import cost_summary_table, excess_summary_table
    from rov_gym.eval.verdict import (
        DIRECTION,
        RATIO,
        SEED_PAIRED,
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
        out += [f'<p class="note">{_e(seeds_note(rows))} {_e(RATIO)}; {_e(DIRECTION)}; '
                f"{_e(SEED_PAIRED)}.</p>",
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
    from rov_gym.eval.families import family_markdown
    from rov_gym.eval.tables import markdown_table
    from rov_gym.eval.verdict import _ranges_lines, training_ranges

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
        sec.append(agent_toggles([s.agent for s in board.ranked(sc.name)], colors))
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
