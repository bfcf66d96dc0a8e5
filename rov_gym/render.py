"""Drawing PoseiBoT-Depth-v0: a side view of the pool with the vehicle, its reference and thrust.

The environment imports this module only when a render mode is asked for, and
this module imports Pillow (and, for ``render_mode="human"``, matplotlib) only
when it draws, so that an environment without a render mode pays nothing.

Two layers, the pure one in two modules re-exported here:

- :class:`Snapshot` (:mod:`rov_gym.render_snapshot`) and :func:`draw_frame`
  (:mod:`rov_gym.render_draw`, with the colours and the layout): a frame is a pure
  function of an explicit snapshot of the vehicle and its task, so that recorded
  episodes (and several agents' episodes side by side, :mod:`rov_gym.eval.video`) are
  drawn exactly as the live environment is.
- :class:`Renderer` (this module): what ``env.render()`` uses. It reads the
  environment's state at render time, keeps the vehicle's recent depths as a trail and
  returns the frame (``"rgb_array"``) or shows it in a window (``"human"``).

The frame
---------
The vertical axis is depth, to scale: the surface at the top, the floor at
``pool_depth``, a depth scale on the left. The vehicle is drawn to the same
scale at its true depth and pitch (body ``x_b`` forward, to the right; nose up
for a positive pitch). The horizontal axis around the vehicle is time: the
reference depth for the next ``preview_steps`` control steps runs to the right of
the vehicle (what the agent sees in its observation), the reference and the
vehicle's depth of the last seconds trail to the left. Each thruster's produced
thrust is an arrow from the thruster along the force it exerts on the vehicle,
full length at ``thrust_limit`` and growing with the square root of
``|T| / thrust_limit`` in between (:func:`arrow_length`); a white tick marks the
commanded thrust. The header gives the time, depth, reference, depth error,
pitch and the four thrusts; frames at least 560 px wide carry a key to the
symbols in their lower right corner.
"""

from __future__ import annotations

import logging
import time as _time
from collections import deque
from typing import Any

import numpy as np
from gymnasium import error

from rov_gym.render_draw import (
    _INSTALL,
    DEFAULT_SIZE,
    FRAME_COLORS,
    VEHICLE_COLOR,
    Layout,
    _pil,
    arrow_length,
    draw_frame,
    frame_layout,
)
from rov_gym.render_snapshot import Snapshot, horizon_steps, trail_of

__all__ = [
    "DEFAULT_SIZE",
    "FRAME_COLORS",
    "RENDER_MODES",
    "VEHICLE_COLOR",
    "Layout",
    "Renderer",
    "Snapshot",
    "arrow_length",
    "draw_frame",
    "frame_layout",
    "horizon_steps",
    "trail_of",
]

_log = logging.getLogger(__name__)
RENDER_MODES = ("human", "rgb_array")


# ---------------------------------------------------------------------------- renderer
class Renderer:
    """Renders a PoseiBoT-Depth-v0 environment; ``env.render()`` delegates to it.

    Parameters
    ----------
    env : PoseiBoTDepthEnv or a wrapper of it
        Kept as ``env.unwrapped``; its state is read at each :meth:`render`.
    size : (width, height)
        Frame size in pixels.

    Notes
    -----
    The renderer remembers the depths it has drawn during the current episode
    (a new episode is recognized by the step index going back) and draws the
    last seconds of them as a trail. ``render("human")`` shows the frame in a
    matplotlib window, paced to ``env.metadata["render_fps"]``; on a machine
    without a display it logs one warning and shows nothing.
    """

    def __init__(self, env: Any, size: tuple[int, int] = DEFAULT_SIZE) -> None:
        _pil()
        self.env = env.unwrapped
        self.size = (int(size[0]), int(size[1]))
        steps = horizon_steps(self.env.config.preview_steps, self.env.config.control_period)
        self._trail: deque[tuple[int, float, float]] = deque(maxlen=steps + 1)
        self._window: _Window | None = None
        self._headless = False

    def snapshot(self) -> Snapshot:
        """The environment's :class:`Snapshot` now."""
        return Snapshot.from_env(self.env)

    def frame(self) -> np.ndarray:
        """The current frame as a ``(height, width, 3)`` uint8 array."""
        snap = self.snapshot()
        k = int(self.env.sim_state.step)
        if self._trail and k <= self._trail[-1][0]:
            if k == self._trail[-1][0]:
                self._trail.pop()  # drawn again at the same step
            else:
                self._trail.clear()  # a new episode
        self._trail.append((k, snap.time, snap.depth))
        trail = [(t, z) for _, t, z in list(self._trail)[:-1]]
        return draw_frame(snap, trail=trail, size=self.size)

    def render(self, mode: str) -> np.ndarray | None:
        """Draw the frame; return it for ``"rgb_array"``, show it for ``"human"``."""
        if mode not in RENDER_MODES:
            raise ValueError(f"render mode must be one of {list(RENDER_MODES)}, got {mode!r}")
        frame = self.frame()
        if mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _show(self, frame: np.ndarray) -> None:
        if self._headless:
            return
        if self._window is None:
            fps = self.env.metadata.get("render_fps") or round(1.0 / self.env.config.control_period)
            self._window = _Window.open(frame, float(fps))
            if self._window is None:
                self._headless = True
            return
        self._window.show(frame)

    def close(self) -> None:
        """Close the window, if one was opened."""
        if self._window is not None:
            self._window.close()
            self._window = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_window"] = None  # a window belongs to this process only
        return state


class _Window:
    """A matplotlib figure that shows frames at a fixed rate."""

    def __init__(self, plt: Any, fig: Any, image: Any, fps: float) -> None:
        self._plt, self._fig, self._image = plt, fig, image
        self._period = 1.0 / fps
        self._last = _time.perf_counter()

    @classmethod
    def open(cls, frame: np.ndarray, fps: float) -> _Window | None:
        try:
            import matplotlib
        except ImportError as e:
            raise error.DependencyNotInstalled(
                f'render_mode="human" needs matplotlib, which is not installed: run `{_INSTALL}` '
                '(or use render_mode="rgb_array")'
            ) from e
        backend = str(matplotlib.get_backend()).lower()
        if not _interactive(backend):
            _log.warning(
                'render_mode="human": matplotlib backend %r shows no window (no display?); '
                'nothing will be shown. Use render_mode="rgb_array" to record frames.',
                backend,
            )
            return None
        import matplotlib.pyplot as plt

        h, w = frame.shape[:2]
        fig = plt.figure("PoseiBoT-Depth-v0", figsize=(w / 100, h / 100), dpi=100)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        image = ax.imshow(frame, interpolation="nearest")
        plt.show(block=False)
        fig.canvas.flush_events()
        return cls(plt, fig, image, fps)

    def show(self, frame: np.ndarray) -> None:
        if not self._plt.fignum_exists(self._fig.number):
            return  # the user closed the window
        self._image.set_data(frame)
        self._fig.canvas.draw_idle()
        wait = self._period - (_time.perf_counter() - self._last)
        self._fig.canvas.start_event_loop(max(wait, 1e-3))
        self._last = _time.perf_counter()

    def close(self) -> None:
        self._plt.close(self._fig)


def _interactive(backend: str) -> bool:
    """Whether a matplotlib backend opens windows."""
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        return backend in backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup

        return backend in {b.lower() for b in rcsetup.interactive_bk}
