"""Clips of PoseiBoT-Depth-v0 episodes: one agent, or several side by side on the same reference.

An episode is recorded as a list of :class:`rov_gym.render.Snapshot` (one after
``reset`` and one after each ``step``, :func:`record_episode`) and drawn later
with :func:`rov_gym.render.draw_frame`, so that a clip shows exactly what
``env.render()`` shows. Clips are GIF (Pillow, always available with the
``render`` extra) or MP4 (imageio with its ffmpeg plugin, ``imageio-ffmpeg``),
chosen by the file's suffix, and are written atomically.

Example::

    from rov_gym.baselines.pd import PDAgent
    from rov_gym.eval.video import record_episode, write_episode_video

    env = gym.make("PoseiBoT-Depth-v0")
    snapshots = record_episode(env, PDAgent(env), seed=0)
    write_episode_video(snapshots[::2], "pd.gif", fps=5)  # every other step, real time
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import error

try:  # fail at import, so that a command line can check for the extra up front
    import PIL  # noqa: F401
except ImportError as e:
    raise ImportError(
        'rov_gym.eval.video draws with Pillow, which is not installed: run `pip install "rov-gym[render]"`'
    ) from e

from rov_gym.render import (  # noqa: E402
    DEFAULT_SIZE,
    FRAME_COLORS,
    VEHICLE_COLOR,
    Snapshot,
    draw_frame,
    horizon_steps,
)

__all__ = [
    "AGENT_COLORS",
    "Snapshot",
    "VIDEO_SUFFIXES",
    "record_episode",
    "render_episode",
    "side_by_side_frames",
    "write_episode_video",
    "write_side_by_side",
]

#: File suffixes a clip can have, and what writes them.
VIDEO_SUFFIXES = {".gif": "Pillow", ".mp4": "imageio + imageio-ffmpeg"}
#: Vehicle colours of the agents in a side-by-side clip, in order.
AGENT_COLORS = (
    VEHICLE_COLOR,
    (255, 112, 92),
    (168, 232, 64),
    (206, 150, 255),
    (255, 150, 206),
    (240, 240, 240),
)
#: Width of the dark gap between panels of a side-by-side clip (px).
PANEL_GAP = 3
#: Panel size of a side-by-side clip (px).
PANEL_SIZE = (420, 480)


def record_episode(
    env: Any, agent: Any, seed: int | None = None, max_steps: int | None = None
) -> list[Snapshot]:
    """Run one episode of ``agent`` in ``env`` and return its snapshots.

    Parameters
    ----------
    env : gymnasium.Env
        A PoseiBoT-Depth-v0 environment, wrapped or not; snapshots are read from
        ``env.unwrapped`` (the agent sees only the observations).
    agent : object
        Anything with ``predict(observation, ...) -> (action, state)``; its
        ``reset()``, if it has one, is called first.
    seed : int, optional
        Seed of ``env.reset``.
    max_steps : int, optional
        Stop after this many steps (default: at the end of the episode).

    Returns
    -------
    list of Snapshot
        ``1 + steps`` snapshots: after ``reset`` and after each ``step``; the last
        one of a terminated episode carries the termination reason as its status.
    """
    if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 0):
        raise ValueError(f"max_steps must be None or an integer >= 0, got {max_steps!r}")
    if max_steps is not None:  # a part of an episode: the env stops early
        from gymnasium.wrappers import TimeLimit

        env = TimeLimit(env, max(1, max_steps)) if max_steps else env
    if max_steps == 0:
        env.reset(seed=seed)
        return [Snapshot.from_env(env)]
    from rov_gym.rollout import run_episode

    if not hasattr(agent, "reset"):
        agent = _Resettable(agent)
    record = run_episode(agent, env, seed, snapshot=Snapshot.from_env)
    return record.snapshots


class _Resettable:
    """An agent without ``reset`` (``record_episode`` accepts any ``predict``)."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent

    def reset(self) -> None:
        pass

    def predict(self, *args: Any, **kwargs: Any) -> Any:
        return self.agent.predict(*args, **kwargs)


def render_episode(
    snapshots: Iterable[Snapshot],
    *,
    size: tuple[int, int] = DEFAULT_SIZE,
    label: str | None = None,
    color: tuple[int, int, int] = VEHICLE_COLOR,
) -> Iterator[np.ndarray]:
    """The frames of a recorded episode, each with the trail of the snapshots before it."""
    trail: deque[tuple[float, float]] = deque()
    for i, s in enumerate(snapshots):
        if not isinstance(s, Snapshot):
            raise TypeError(f"item {i} is a {type(s).__name__}, expected a Snapshot")
        window = horizon_steps(len(s.reference) - 1, s.control_period) * s.control_period
        while trail and trail[0][0] < s.time - window - s.control_period:
            trail.popleft()
        if trail and trail[-1][0] >= s.time:
            trail.clear()  # a new episode in the same sequence
        yield draw_frame(s, trail=trail, size=size, label=label, color=color)
        trail.append((s.time, s.depth))


def side_by_side_frames(
    recordings: Mapping[str, Sequence[Snapshot]],
    *,
    panel_size: tuple[int, int] = PANEL_SIZE,
) -> Iterator[np.ndarray]:
    """Frames with one panel per agent, all on the same reference and clock.

    An episode that ended early (termination) stays on its last frame, with its
    termination reason shown, until the longest one ends.
    """
    names = list(recordings)
    if not names:
        raise ValueError("recordings must hold at least one agent's snapshots, got none")
    if len(names) > len(AGENT_COLORS):
        raise ValueError(
            f"at most {len(AGENT_COLORS)} agents fit side by side, got {len(names)}: {names}"
        )
    runs = []
    for name in names:
        run = list(recordings[name])
        if not run:
            raise ValueError(f"recordings[{name!r}] is empty: record at least one snapshot")
        runs.append(run)
    first = runs[0][0]
    for name, run in zip(names[1:], runs[1:], strict=True):
        s = run[0]
        if s.control_period != first.control_period or s.time != first.time:
            raise ValueError(
                f"recordings[{name!r}] starts at t={s.time} s with control period "
                f"{s.control_period} s, but recordings[{names[0]!r}] at t={first.time} s with "
                f"{first.control_period} s: side-by-side clips need the same clock"
            )
        n = min(len(run), len(runs[0]))
        if not all(
            np.allclose(a.reference, b.reference, atol=1e-9)
            for a, b in zip(run[:n], runs[0][:n], strict=True)
        ):
            raise ValueError(
                f"recordings[{name!r}] and recordings[{names[0]!r}] follow different "
                "references: side-by-side clips compare agents on the same scenario"
            )
    n = max(len(run) for run in runs)
    padded = [run + [run[-1]] * (n - len(run)) for run in runs]
    panels = [
        render_episode(run, size=panel_size, label=name, color=AGENT_COLORS[i])
        for i, (name, run) in enumerate(zip(names, padded, strict=True))
    ]
    gap = np.full((panel_size[1], PANEL_GAP, 3), 12, dtype=np.uint8)
    for frames in zip(*panels, strict=True):
        parts: list[np.ndarray] = []
        for f in frames:
            if parts:
                parts.append(gap)
            parts.append(f)
        yield np.concatenate(parts, axis=1)


def write_episode_video(
    frames_or_snapshots: Iterable[np.ndarray] | Iterable[Snapshot],
    path: str | os.PathLike[str],
    fps: float,
    *,
    size: tuple[int, int] = DEFAULT_SIZE,
    label: str | None = None,
) -> Path:
    """Write a clip of one episode, from its frames or its recorded snapshots.

    Parameters
    ----------
    frames_or_snapshots : iterable of ndarray or of Snapshot
        ``(H, W, 3)`` uint8 frames (for example ``env.render()``'s), or snapshots
        (:func:`record_episode`), which are drawn with :func:`render_episode`.
    path : path-like
        Where to write; its suffix picks the format (``.gif`` or ``.mp4``). The
        file is written under a temporary name in the same folder and then
        renamed, so that a reader never sees half a clip.
    fps : float
        Playback frames per second. Real time is ``1 / (control_period * stride)``
        for every ``stride``-th step's snapshot.
    size, label : optional
        Frame size and header label when drawing snapshots.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    items = iter(frames_or_snapshots)
    try:
        head = next(items)
    except StopIteration:
        raise ValueError("frames_or_snapshots is empty: a clip needs at least one frame") from None

    def chained() -> Iterator[Any]:
        yield head
        yield from items

    if isinstance(head, Snapshot):
        frames: Iterable[np.ndarray] = render_episode(chained(), size=size, label=label)
    else:
        frames = chained()
    return _write(frames, path, fps)


def write_side_by_side(
    recordings: Mapping[str, Sequence[Snapshot]],
    path: str | os.PathLike[str],
    fps: float,
    *,
    panel_size: tuple[int, int] = PANEL_SIZE,
) -> Path:
    """Write one clip with each agent's vehicle in its own panel, on the same reference.

    Parameters
    ----------
    recordings : mapping of agent name to list of Snapshot
        One recorded episode per agent, all of the same scenario and seed (the
        same reference and clock; checked). Panels appear in the mapping's order,
        each labelled with the agent's name and its vehicle in its own colour.
    path, fps :
        As for :func:`write_episode_video`.
    panel_size : (width, height)
        Size of each agent's panel (px).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    return _write(side_by_side_frames(recordings, panel_size=panel_size), path, fps)


# ---------------------------------------------------------------------------- writers
def _check_target(path: str | os.PathLike[str], fps: float) -> tuple[Path, str]:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(
            f"video path must end in one of {sorted(VIDEO_SUFFIXES)}, got {str(path)!r}"
        )
    try:
        ok = math.isfinite(float(fps)) and 0.0 < float(fps) <= 100.0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"fps must be a number in (0, 100], got {fps!r}")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"folder {str(path.parent)!r} of the video does not exist")
    return path, suffix


def _checked(frames: Iterable[np.ndarray]) -> Iterator[np.ndarray]:
    shape = None
    for i, f in enumerate(frames):
        f = np.asarray(f)
        if f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
            raise ValueError(
                f"frame {i} must be an (H, W, 3) uint8 array, got {f.dtype} of shape {f.shape}"
            )
        if shape is None:
            shape = f.shape
        elif f.shape != shape:
            raise ValueError(f"frame {i} has shape {f.shape}, the first frame {shape}")
        yield f


def _write(frames: Iterable[np.ndarray], path: str | os.PathLike[str], fps: float) -> Path:
    path, suffix = _check_target(path, fps)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{suffix}")
    try:
        n = (_write_gif if suffix == ".gif" else _write_mp4)(_checked(frames), tmp, float(fps))
        if n == 0:
            raise ValueError("no frames to write: a clip needs at least one frame")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _palette_source(first: np.ndarray) -> np.ndarray:
    """The first frame with a strip of every colour the drawing uses, to build the palette.

    One palette for all frames keeps colours steady (no flicker) and lets the GIF
    encoder store only what changed from frame to frame.
    """
    colors = np.array(list(FRAME_COLORS) + list(AGENT_COLORS), dtype=np.uint8)
    swatch = np.repeat(np.repeat(colors[None, :, :], 8, axis=0), 8, axis=1)
    strip = np.zeros((8, first.shape[1], 3), dtype=np.uint8)
    width = min(swatch.shape[1], first.shape[1])
    strip[:, :width] = swatch[:, :width]
    return np.concatenate([first, strip, strip, strip], axis=0)


def _write_gif(frames: Iterator[np.ndarray], tmp: Path, fps: float) -> int:
    try:
        from PIL import Image
    except ImportError as e:
        raise error.DependencyNotInstalled(
            'GIF clips need Pillow, which is not installed: run `pip install "rov-gym[render]"`'
        ) from e
    first = next(frames, None)
    if first is None:
        return 0
    palette = Image.fromarray(_palette_source(first)).quantize(
        colors=255, method=Image.Quantize.MEDIANCUT
    )

    def indexed(frame: np.ndarray) -> Any:
        return Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE)

    images = [indexed(first)] + [indexed(f) for f in frames]
    images[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=max(10, int(round(1000.0 / fps))),
        loop=0,
    )
    return len(images)


def _write_mp4(frames: Iterator[np.ndarray], tmp: Path, fps: float) -> int:
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401
    except ImportError as e:
        raise error.DependencyNotInstalled(
            "MP4 clips need imageio and imageio-ffmpeg: run `pip install imageio imageio-ffmpeg` "
            "(or write a .gif, which needs only Pillow)"
        ) from e
    n = 0
    writer = imageio.get_writer(
        tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264", macro_block_size=2
    )
    try:
        for frame in frames:
            h, w = frame.shape[:2]
            if h % 2 or w % 2:  # yuv420p needs even sizes
                frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
            writer.append_data(frame)
            n += 1
    finally:
        writer.close()
    return n
