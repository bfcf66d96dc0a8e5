"""A leaderboard's results written, and what is checked before its episodes run: the one
place ``rov_gym.eval.run`` and ``rov-leaderboard`` share for both.

:func:`write_results` writes ``--out`` and ``--video`` as one transaction;
:func:`folders_overlap` refuses an ``--out`` and a ``--video`` inside each other;
:func:`check_episode_memory` refuses a run whose episodes cannot fit in memory.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rov_gym.outputs import staged_output

#: The command whose runs the output folders are marked as (``rov_gym.outputs``).
PROG = "rov-leaderboard"


def folders_overlap(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are the same folder or one lies inside the other."""
    ra, rb = a.resolve(), b.resolve()
    return ra == rb or ra in rb.parents or rb in ra.parents


#: Bytes the leaderboard holds per episode (its metrics, and its row of the JSON document
#: while that is written), and per step of an episode whose record is kept (``--traces``).
EPISODE_BYTES = 4096
RECORD_STEP_BYTES = 16 * 8 * 2


def check_episode_memory(agents: Sequence, scenarios: Sequence, seeds: Sequence[int],
                         traces: bool = False) -> None:  # fmt: skip
    """Refuse, before any episode, a leaderboard whose episodes cannot fit in memory
    (agents x training runs x scenarios x seeds; every step of each with ``--traces``)."""
    from rov_gym.config import TaskConfig
    from rov_gym.errors import check_memory

    runs = sum(len(a.runs()) if hasattr(a, "runs") else 1 for a in agents)
    per_seed = 0.0
    for sc in scenarios:
        steps = TaskConfig.from_kwargs(**dict(sc.env_kwargs)).n_steps if traces else 0
        per_seed += runs * (EPISODE_BYTES + steps * RECORD_STEP_BYTES)
    what = f"{runs} agent runs x {len(scenarios)} scenarios x {len(seeds)} seeds" + (
        " with every step kept (--traces)" if traces else ""
    )
    check_memory("the number of seeds", len(seeds), per_seed * len(seeds), per_seed, what)


def write_results(board: Any, out: Path | None, video: Path | None, formats: tuple,
                  traces: bool, details: dict, command: str = PROG) -> list[str]:  # fmt: skip
    """Write ``out`` (``formats``, the traces, ``index.html``) and ``video``, each into a
    temporary sibling renamed into place only when both are complete
    (:func:`rov_gym.outputs.staged_output`, marked as runs of ``command``); the lines
    ``wrote PATH`` to print, ``out``'s first."""
    from contextlib import ExitStack

    from rov_gym.eval.html import gif_links, write_html
    from rov_gym.eval.report import write_outputs, write_videos

    lines = []
    with ExitStack() as stack:
        if video is not None:
            vtmp = stack.enter_context(staged_output(video, command, details))
            written = write_videos(board, vtmp)
            lines += [f"wrote {video / path.relative_to(vtmp)}" for path in written]
        if out is not None:
            tmp = stack.enter_context(staged_output(out, command, details))
            written = write_outputs(board, tmp, formats, details)
            if traces:
                from rov_gym.eval.traces import write_traces

                written += write_traces(board, tmp / "traces")
            gifs = gif_links(vtmp, video, out, board.scenarios) if video is not None else {}
            written.append(write_html(board, tmp, gifs))
            out_lines = [f"wrote {out / path.relative_to(tmp)}" for path in written]
            lines = out_lines + lines
    return lines
