"""The trials table of a sweep: one row per trial, folded from Tune's results, written as
``trials.md``, ``.csv``, ``.json`` and ``best.yaml``."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write_json, atomic_write_text
from rov_gym.train.sweep.layout import (
    BEST_FILE,
    TABLE,
    TRIALS_DIR,
)
from rov_gym.train.sweep.space import SearchSpace

#: States of trials that are neither ranked nor candidates for best.yaml.
UNRANKED = ("failed", "lost")


def new_row(trial_id: str, number: int, sampled: Mapping[str, Any], space: SearchSpace) -> dict:
    """A trials-table row for a trial that has not reported yet (``number``: its place in
    the order the trials started, from 1)."""
    return {
        "trial": str(trial_id),
        "number": int(number),
        "state": "pending",
        "why": "",
        "score": None,
        "best_timesteps": None,
        "timesteps": 0,
        "curve": [],
        "hyperparameters": space.searched(sampled),
        "config": dict(sampled),
        "failures": 0,
        "worker": None,
        "error": None,
        "traceback": None,
        "out": f"{TRIALS_DIR}/{trial_id}",
    }


def add_result(row: dict, result: Mapping[str, Any]) -> None:
    """Fold one Tune result of the trial into its row."""
    if result.get("worker"):
        row["worker"] = result["worker"]
    if result.get("failed"):
        return
    if "timesteps" not in result or "cost" not in result:
        return
    t, c = int(result["timesteps"]), float(result["cost"])
    curve = {int(p[0]): p[1] for p in row["curve"]}
    curve[t] = c
    row["curve"] = [[k, curve[k]] for k in sorted(curve)]
    row["timesteps"] = max(row["curve"][-1][0], int(row.get("timesteps") or 0))
    best_t, best_c = min(row["curve"], key=lambda p: (p[1], p[0]))
    row["score"], row["best_timesteps"] = best_c, best_t
    if row["state"] in ("pending", "running"):
        row["state"] = "running"


def finish_row(row: dict, last: Mapping[str, Any] | None, scheduler: str) -> None:
    """Set the state of a trial that ended without a Tune error."""
    last = last or {}
    if last.get("failed"):
        text = str(last.get("error") or "")
        row["state"], row["traceback"] = "failed", text
        row["error"] = _last_line(text)
        row["why"] = f"failed: {row['error']}"
    elif last.get("finished"):
        row["state"], row["why"] = "completed", f"completed {row['timesteps']} steps"
    elif row["curve"]:
        row["state"] = "stopped"
        row["why"] = f"stopped by {scheduler} at {row['timesteps']} steps"
    else:
        row["state"], row["why"] = "stopped", "stopped before its first evaluation"


def mark_lost(rows: Any, known: set[str]) -> None:
    """Mark the unfinished rows of trials that Tune no longer knows: a sweep killed before
    Tune saved its state again loses the trials it had started since, and draws their
    configurations anew (the searcher's state is restored too) under new ids."""
    for row in rows:
        if row["trial"] not in known and row["state"] in ("pending", "running"):
            row["state"] = "lost"
            row["why"] = "interrupted with the sweep, before Tune saved it; drawn again"


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def best_row(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The trial with the lowest score (ties: the earlier trial); None if none scored."""
    scored = [r for r in rows if r.get("score") is not None and r["state"] not in UNRANKED]
    if not scored:
        return None
    return min(scored, key=lambda r: (r["score"], r["number"]))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(", ", ": "))
    return str(v)


def _steps(t: Any) -> str:
    if t is None:
        return ""
    t = int(t)
    return f"{t // 1000}k" if t >= 1000 and t % 1000 == 0 else str(t)


def render_markdown(info: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str:
    """The trials table as Markdown: ranked by score, each trial's curve and failures below."""
    names = list(info.get("parameters", []))
    ranked = sorted(rows, key=lambda r: (r.get("score") is None or r["state"] in UNRANKED,
                                         r.get("score") or 0.0, r["number"]))  # fmt: skip
    lines = [
        f"# rov-sweep: {info.get('algo', '').upper()} on {info.get('env_id', '')}",
        "",
        f"{len(rows)} of {info.get('trials')} trials, {info.get('timesteps')} steps each, "
        f"scheduler {info.get('scheduler')}, seed {info.get('seed')}; score: the best "
        "evaluation cost of the run (task cost on the held-out seeds, lower is better).",
        "",
    ]
    head = ["rank", "trial", "state", "score", "at", "steps", *names, "why"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---" for _ in head) + "|")
    for i, r in enumerate(ranked, 1):
        hp = r.get("hyperparameters", {})
        cells = [
            str(i) if r.get("score") is not None and r["state"] not in UNRANKED else "",
            r["trial"],
            r["state"],
            _fmt(r.get("score")),
            _steps(r.get("best_timesteps")),
            _steps(r.get("timesteps")),
            *(_fmt(hp.get(n)).replace("|", "\\|") for n in names),
            str(r.get("why", "")).replace("|", "\\|"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Curves (timesteps: cost)", ""]
    for r in sorted(rows, key=lambda r: r["number"]):
        pts = ", ".join(f"{_steps(t)}: {c:.4g}" for t, c in r["curve"]) or "none"
        lines.append(f"- {r['trial']}: {pts}")
    failed = [r for r in rows if r.get("traceback")]
    if failed:
        lines += ["", "## Failures", ""]
        for r in sorted(failed, key=lambda r: r["number"]):
            lines += [f"### {r['trial']}", "", "```", str(r["traceback"]).rstrip(), "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def render_csv(info: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str:
    """The trials table as CSV: one row per trial, curve as JSON."""
    names = list(info.get("parameters", []))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["trial", "state", "why", "score", "best_timesteps", "timesteps", "failures",
                "worker", *names, "curve", "traceback"])  # fmt: skip
    for r in sorted(rows, key=lambda r: r["number"]):
        hp = r.get("hyperparameters", {})
        score = "" if r.get("score") is None else repr(r["score"])
        w.writerow([r["trial"], r["state"], r.get("why", ""), score, r.get("best_timesteps") or "", r.get("timesteps") or 0,
                    r.get("failures", 0), r.get("worker") or "",
                    *(json.dumps(hp.get(n)) for n in names), json.dumps(r["curve"]),
                    r.get("traceback") or ""])  # fmt: skip
    return buf.getvalue()


def best_yaml(info: Mapping[str, Any], row: Mapping[str, Any], space: SearchSpace) -> str:
    """``best.yaml``: the trial's hyperparameters in the layout of train/<algo>.yaml."""
    import yaml

    hp = space.hyperparameters(row["config"], info.get("timesteps"))
    header = (
        f"# Written by rov-sweep: the best of {info.get('algo')} trials in {info.get('out')}\n"
        f"# trial {row['trial']}: best evaluation cost {row['score']:.6g} at "
        f"{row['best_timesteps']} of {row['timesteps']} steps ({row['state']}).\n"
        f"# rov-train --algo {info.get('algo')} --config best.yaml --out DIR\n"
    )
    body = yaml.safe_dump({space.env_id: hp}, sort_keys=False, default_flow_style=None)
    return header + body


def write_tables(out: Path, info: Mapping[str, Any], rows: Sequence[Mapping[str, Any]],
                 space: SearchSpace) -> None:  # fmt: skip
    """Write ``trials.md``, ``.csv``, ``.json`` and ``best.yaml`` (if a trial scored),
    each atomically."""
    out = Path(out)
    ordered = sorted(rows, key=lambda r: r["number"])
    best = best_row(ordered)
    atomic_write_json(out / f"{TABLE}.json",
                      {"sweep": dict(info), "best": best["trial"] if best else None,
                       "trials": ordered}, allow_nan=False, default=str)  # fmt: skip
    atomic_write_text(out / f"{TABLE}.csv", render_csv(info, ordered))
    atomic_write_text(out / f"{TABLE}.md", render_markdown(info, ordered))
    if best is not None:
        atomic_write_text(out / BEST_FILE, best_yaml(info, best, space))


def read_rows(out: Path) -> list[dict]:
    """The rows of an existing ``trials.json`` (empty if there is none)."""
    try:
        return list(json.loads((Path(out) / f"{TABLE}.json").read_text())["trials"])
    except (OSError, ValueError, KeyError, TypeError):
        return []
