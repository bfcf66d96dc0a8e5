"""One colour per agent, the same in every plot and on the web page: 20 distinct colours.

Matplotlib's default cycle repeats after 10 (with it ``mpc-offset-free`` and ``sac`` were
both blue). :data:`PALETTE` is matplotlib's ``tab10`` followed by ten colours of Sasha
Trubetskoy's "20 distinct colours" list (2017) that are far from the first ten; every
pair differs by at least :data:`MIN_DISTANCE` in RGB (``tests/test_html_report.py``).
"""

from __future__ import annotations

from collections.abc import Iterable

PALETTE = (
    "#1f77b4",  # tab10 blue
    "#ff7f0e",  # orange
    "#2ca02c",  # green
    "#d62728",  # red
    "#9467bd",  # purple
    "#8c564b",  # brown
    "#e377c2",  # pink
    "#7f7f7f",  # grey
    "#bcbd22",  # olive yellow
    "#17becf",  # cyan
    "#000075",  # navy (Trubetskoy)
    "#800000",  # maroon
    "#808000",  # olive
    "#f032e6",  # magenta
    "#469990",  # teal
    "#bfef45",  # lime
    "#ffe119",  # yellow
    "#000000",  # black
    "#dcbeff",  # lavender
    "#ffd8b1",  # apricot
)
#: Smallest Euclidean RGB distance (0-255 per channel) between two colours of the palette.
MIN_DISTANCE = 60.0


def agent_colors(names: Iterable[str]) -> dict[str, str]:
    """A colour per agent in the order given (distinct up to 20 agents, then repeating)."""
    out: dict[str, str] = {}
    for name in names:
        if name not in out:
            out[name] = PALETTE[len(out) % len(PALETTE)]
    return out


def rgb(color: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` as integers."""
    return tuple(int(color[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]
