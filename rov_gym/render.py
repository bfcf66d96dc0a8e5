"""Drawing PoseiBoT-Depth-v0: a side view of the pool with the vehicle, its reference and thrust.

The environment imports this module only when a render mode is asked for, and
this module imports Pillow (and, for ``render_mode="human"``, matplotlib) only
when it draws, so that an environment without a render mode pays nothing.

Two layers:

- :class:`Snapshot` and :func:`draw_frame`: a frame is a pure function of an
  explicit snapshot of the vehicle and its task, so that recorded episodes (and
  several agents' episodes side by side, :mod:`eval.video`) are drawn exactly as
  the live environment is.
- :class:`Renderer`: what ``env.render()`` uses. It reads the environment's state
  at render time, keeps the vehicle's recent depths as a trail and returns the
  frame (``"rgb_array"``) or shows it in a window (``"human"``).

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
full length at ``thrust_limit``; a white tick marks the commanded thrust. The
header gives the time, depth, reference, depth error, pitch and the four thrusts.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import error

from rov_gym.vehicle import PAPER_SPHEROID, PAPER_THRUSTER_POSITIONS, THRUSTER_DIRECTIONS

__all__ = [
    "DEFAULT_SIZE",
    "Layout",
    "Renderer",
    "Snapshot",
    "VEHICLE_COLOR",
    "draw_frame",
    "trail_of",
]

_log = logging.getLogger(__name__)

#: Frame size (width, height) in pixels of ``env.render()``.
DEFAULT_SIZE = (640, 480)
#: Body colour of the vehicle (RGB); :func:`draw_frame` uses no other pixel of this colour.
VEHICLE_COLOR = (255, 184, 28)
RENDER_MODES = ("human", "rgb_array")
_INSTALL = 'pip install "rov-gym[render]"'

_HEADER_BG = (22, 30, 42)
_HEADER_TEXT = (226, 232, 238)
_HEADER_DIM = (150, 162, 176)
_AIR = (206, 224, 236)
_WATER_TOP = (70, 160, 204)
_WATER_BOTTOM = (14, 48, 92)
_FLOOR = (186, 162, 116)
_FLOOR_EDGE = (120, 100, 66)
_SCALE_BG = (30, 40, 54)
_SCALE_TEXT = (214, 222, 230)
_GRID = (255, 255, 255)
_REF_PREVIEW = (255, 255, 255)
_REF_PAST = (176, 206, 226)
_TRAIL = (255, 226, 140)
_OUTLINE = (70, 46, 0)
_FRAME = (64, 68, 78)
_THRUSTER = (34, 36, 44)
_THRUST = (110, 250, 150)
_THRUST_GUIDE = (120, 150, 176)
_COMMAND = (255, 255, 255)
_WARN = (255, 96, 84)

#: Body half-length and half-height (m) drawn for the hull: the M_r spheroid of rov_gym.vehicle.
_HULL = (PAPER_SPHEROID.a, PAPER_SPHEROID.b * 0.62)
#: Largest arrow (thrust_limit) as a length in metres at the vehicle's scale.
_ARROW_M = 0.8
#: T1 and T2 sit port and starboard at the same x and z: one hides the other in a side
#: view, so they are drawn this far (m) above and below their true height.
_SURGE_OFFSET = 0.07


def _pil() -> tuple[Any, Any, Any]:
    """Pillow's Image, ImageDraw and ImageFont, or Gymnasium's DependencyNotInstalled."""
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as e:
        raise error.DependencyNotInstalled(
            f"Rendering PoseiBoT-Depth-v0 needs Pillow, which is not installed: run `{_INSTALL}`"
        ) from e
    return Image, ImageDraw, ImageFont


# --------------------------------------------------------------------------- snapshot
def _floats(name: str, value: Any, shape: tuple[int, ...] | None = None) -> tuple:
    arr = np.asarray(value, dtype=float)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"Snapshot.{name} must have shape {shape}, got {arr.shape}")
    if arr.ndim == 1 and shape is None and arr.size == 0:
        raise ValueError(f"Snapshot.{name} must hold at least one value, got none")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Snapshot.{name} must be finite, got {value!r}")
    return tuple(map(tuple, arr.tolist())) if arr.ndim == 2 else tuple(arr.tolist())


@dataclass(frozen=True)
class Snapshot:
    """What one frame shows: the vehicle and its task at one control step.

    Everything :func:`draw_frame` needs, in SI units, so that episodes can be
    recorded (``Snapshot.from_env(env)`` after each step) and drawn later.

    Attributes
    ----------
    time : float
        Episode time (s).
    depth : float
        True depth of the CG, ``z`` (m, positive down).
    pitch : float
        True pitch ``theta`` (rad, positive nose up).
    thrust : tuple of 4 float
        Produced thrusts ``[T1, T2, T3, T4]`` (N), positive along each thruster's axis
        (T1, T2 forward, T3, T4 down along ``z_b``).
    reference : tuple of float
        Reference depth now and at the next ``preview_steps`` control steps (m).
    reference_past : tuple of float
        Reference depth at the control steps before now, oldest first (m); may be empty.
    command : tuple of 4 float or None
        Commanded thrusts (N) before the thruster lag, or None if unknown.
    control_period, pool_depth, thrust_limit : float
        The environment's configuration (s, m, N).
    thruster_positions : tuple of 4 (x, y, z)
        Thruster positions relative to the CG in the body frame (m), Table I.
    status : str
        Shown in large letters when not empty, for example the termination reason.
    """

    time: float
    depth: float
    pitch: float
    thrust: tuple
    reference: tuple
    reference_past: tuple = ()
    command: tuple | None = None
    control_period: float = 0.1
    pool_depth: float = 5.0
    thrust_limit: float = 100.0
    thruster_positions: tuple = PAPER_THRUSTER_POSITIONS
    status: str = ""

    def __post_init__(self) -> None:
        for name in ("time", "depth", "pitch", "control_period", "pool_depth", "thrust_limit"):
            v = getattr(self, name)
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"Snapshot.{name} must be a number, got {v!r}") from None
            if not math.isfinite(f):
                raise ValueError(f"Snapshot.{name} must be finite, got {v!r}")
            if name in ("control_period", "pool_depth", "thrust_limit") and f <= 0.0:
                raise ValueError(f"Snapshot.{name} must be > 0, got {v!r}")
            object.__setattr__(self, name, f)
        object.__setattr__(self, "thrust", _floats("thrust", self.thrust, (4,)))
        object.__setattr__(self, "reference", _floats("reference", self.reference))
        if np.ndim(self.reference) != 1:
            raise ValueError("Snapshot.reference must be a 1-D sequence of depths (m)")
        past = _floats("reference_past", self.reference_past) if len(self.reference_past) else ()
        object.__setattr__(self, "reference_past", past)
        if self.command is not None:
            object.__setattr__(self, "command", _floats("command", self.command, (4,)))
        object.__setattr__(
            self,
            "thruster_positions",
            _floats("thruster_positions", self.thruster_positions, (4, 3)),
        )
        object.__setattr__(self, "status", str(self.status))

    @property
    def depth_ref(self) -> float:
        """Reference depth now (m)."""
        return self.reference[0]

    @property
    def depth_error(self) -> float:
        """Depth error ``z - z_ref`` (m), the error the reward penalizes."""
        return self.depth - self.reference[0]

    @classmethod
    def from_env(
        cls, env: Any, info: dict[str, Any] | None = None, past_steps: int | None = None
    ) -> Snapshot:
        """The snapshot of a PoseiBoT-Depth-v0 environment now (after ``reset`` or ``step``).

        Parameters
        ----------
        env : PoseiBoTDepthEnv or a wrapper of it
            Read through ``env.unwrapped``: its true state, produced thrusts, step
            index and configuration. Nothing of the environment is changed.
        info : dict, optional
            The ``info`` of the last step; its ``"termination_reason"``, if any,
            becomes the snapshot's ``status``.
        past_steps : int, optional
            How many earlier reference points to keep (default: as many as the
            frame shows, see :func:`horizon_steps`).
        """
        base = env.unwrapped
        k = int(base._k)
        state = base._state
        reference = base.reference
        dt = float(base.control_period)
        n_prev = int(base.preview_steps)
        n_past = horizon_steps(n_prev, dt) if past_steps is None else int(past_steps)
        limit = float(base.vehicle.thrust_limit)
        command = None
        active, last = getattr(base, "_active", None), getattr(base, "_last_action", None)
        if active is not None and last is not None:
            command = [0.0, 0.0, 0.0, 0.0]
            for i, a in zip(active, last, strict=False):
                command[i] = float(a) * limit
        status = ""
        if info is not None and info.get("termination_reason"):
            status = str(info["termination_reason"])
        return cls(
            time=k * dt,
            depth=state[2],
            pitch=state[4],
            thrust=tuple(base._thrust),
            reference=reference[k : k + n_prev + 1],
            reference_past=reference[max(0, k - n_past) : k],
            command=command,
            control_period=dt,
            pool_depth=base.pool_depth,
            thrust_limit=limit,
            thruster_positions=base.vehicle.thruster_positions,
            status=status,
        )


def horizon_steps(preview_steps: int, control_period: float) -> int:
    """Control steps shown on each side of the vehicle: the preview, and at least 2 s."""
    return max(int(preview_steps), int(math.ceil(2.0 / control_period - 1e-9)))


def trail_of(snapshots: Sequence[Snapshot]) -> list[tuple[float, float]]:
    """The ``(time, depth)`` trail of a recorded episode, for :func:`draw_frame`."""
    return [(s.time, s.depth) for s in snapshots]


# ----------------------------------------------------------------------------- layout
@dataclass(frozen=True)
class Layout:
    """Where things go in a frame of ``width x height`` pixels.

    Depth maps to rows linearly (:meth:`y`), the surface at ``surface_y`` and the
    floor at ``floor_y``; time relative to now maps to columns (:meth:`x`), now at
    ``now_x``. The vehicle is drawn with ``px_per_m`` in both directions.
    """

    width: int
    height: int
    pool_depth: float
    horizon: float
    """Seconds shown on each side of the vehicle."""
    font_size: int = 13
    header: int = field(init=False)
    surface_y: int = field(init=False)
    floor_y: int = field(init=False)
    scale_x: int = field(init=False)
    now_x: float = field(init=False)
    px_per_m: float = field(init=False)
    px_per_s: float = field(init=False)

    def __post_init__(self) -> None:
        if self.width < 240 or self.height < 200:
            raise ValueError(
                f"frame size must be at least 240 x 200 pixels, got {self.width} x {self.height}"
            )
        line = self.font_size + 4
        header = 3 * line + 10
        surface = header + max(10, self.height // 30)
        floor = self.height - max(14, self.height // 22)
        scale_x = 4 * self.font_size
        now_x = scale_x + 0.46 * (self.width - scale_x)
        for name, v in (
            ("header", header),
            ("surface_y", surface),
            ("floor_y", floor),
            ("scale_x", scale_x),
            ("now_x", now_x),
            ("px_per_m", (floor - surface) / self.pool_depth),
            ("px_per_s", (self.width - 10 - now_x) / self.horizon),
        ):
            object.__setattr__(self, name, v)

    def y(self, depth: float) -> float:
        """Row (px) of a depth (m)."""
        return self.surface_y + depth * self.px_per_m

    def x(self, dt: float) -> float:
        """Column (px) of a time ``dt`` (s) relative to now."""
        return self.now_x + dt * self.px_per_s


# ---------------------------------------------------------------------------- drawing
_CACHE: dict[tuple, Any] = {}


def _font(size: int) -> Any:
    key = ("font", size)
    if key not in _CACHE:
        _, _, ImageFont = _pil()
        try:
            _CACHE[key] = ImageFont.load_default(size=size)
        except (TypeError, AttributeError):  # Pillow < 10.1 has only the bitmap font
            _CACHE[key] = ImageFont.load_default()
    return _CACHE[key]


def _mix(a: tuple, b: tuple, t: float) -> tuple:
    return tuple(int(round(x + (y - x) * t)) for x, y in zip(a, b, strict=True))


def _background(lay: Layout) -> Any:
    """The static part of a frame (air, water, floor, depth scale), drawn once per layout."""
    key = ("bg", lay)
    if key in _CACHE:
        return _CACHE[key]
    Image, ImageDraw, _ = _pil()
    w, h = lay.width, lay.height
    col = np.empty((h, 3), dtype=np.float64)
    rows = np.arange(h)
    t = np.clip((rows - lay.surface_y) / max(1.0, lay.floor_y - lay.surface_y), 0.0, 1.0)
    col[:] = np.array(_WATER_TOP) + (np.array(_WATER_BOTTOM) - np.array(_WATER_TOP)) * t[:, None]
    col[rows < lay.surface_y] = _AIR
    col[rows >= lay.floor_y] = _FLOOR
    img = Image.fromarray(np.repeat(col.round().astype(np.uint8)[:, None, :], w, axis=1), "RGB")
    d = ImageDraw.Draw(img)
    font = _font(lay.font_size - 1)
    # depth grid and scale
    d.rectangle([0, lay.header, lay.scale_x - 1, h], fill=_SCALE_BG)
    step = 0.5 if lay.pool_depth <= 8 else 1.0
    n = int(math.floor(lay.pool_depth / step + 1e-9))
    for i in range(n + 1):
        z = i * step
        y = round(lay.y(z))
        major = abs(z - round(z)) < 1e-9
        if 0 < z < lay.pool_depth and major:
            shade = _mix(_mix(_WATER_TOP, _WATER_BOTTOM, z / lay.pool_depth), _GRID, 0.16)
            d.line([lay.scale_x, y, w, y], fill=shade, width=1)
        d.line([lay.scale_x - (9 if major else 5), y, lay.scale_x - 1, y], fill=_SCALE_TEXT)
        if major:
            d.text((lay.scale_x - 12, y), f"{z:g}", font=font, fill=_SCALE_TEXT, anchor="rm")
    d.text((4, lay.header + 3), "m", font=font, fill=_HEADER_DIM)
    # surface and floor
    d.line([lay.scale_x, lay.surface_y, w, lay.surface_y], fill=(236, 246, 252), width=2)
    d.line([lay.scale_x, lay.floor_y, w, lay.floor_y], fill=_FLOOR_EDGE, width=2)
    # 'now' column
    now = round(lay.now_x)
    for y in range(lay.surface_y + 4, lay.floor_y - 2, 8):
        d.line([now, y, now, y + 3], fill=_mix(_WATER_TOP, _GRID, 0.35))
    _CACHE[key] = img
    return img


def _rotate(pts: Iterable[tuple[float, float]], pitch: float) -> list[tuple[float, float]]:
    """Body (x_b forward, z_b down) to world (x forward, z down) in the x-z plane.

    A positive pitch raises the nose: ``z = -x_b sin(theta) + z_b cos(theta)``.
    """
    c, s = math.cos(pitch), math.sin(pitch)
    return [(xb * c + zb * s, -xb * s + zb * c) for xb, zb in pts]


def _arrow(d: Any, x0: float, y0: float, dx: float, dy: float, color: tuple, width: int) -> None:
    length = math.hypot(dx, dy)
    if length < 1.0:
        d.ellipse([x0 - 2, y0 - 2, x0 + 2, y0 + 2], fill=color)
        return
    ux, uy = dx / length, dy / length
    head = min(9.0, 0.6 * length)
    bx, by = x0 + dx - ux * head, y0 + dy - uy * head
    d.line([x0, y0, bx, by], fill=color, width=width)
    px, py = -uy * head * 0.55, ux * head * 0.55
    d.polygon([(x0 + dx, y0 + dy), (bx + px, by + py), (bx - px, by - py)], fill=color)


def draw_frame(
    snapshot: Snapshot,
    *,
    trail: Sequence[tuple[float, float]] = (),
    size: tuple[int, int] = DEFAULT_SIZE,
    label: str | None = None,
    color: tuple[int, int, int] = VEHICLE_COLOR,
) -> np.ndarray:
    """Draw one frame of the pool, the vehicle, its reference and its thrust.

    Parameters
    ----------
    snapshot : Snapshot
        The vehicle and task at the frame's time.
    trail : sequence of (time, depth)
        Earlier depths of the vehicle (s, m), drawn as a line to the left of it;
        points outside the frame's time window are ignored.
    size : (width, height)
        Frame size in pixels (at least 240 x 200).
    label : str, optional
        A name shown in the header (for example the agent's).
    color : RGB tuple
        Body colour of the vehicle (default :data:`VEHICLE_COLOR`).

    Returns
    -------
    numpy.ndarray
        ``(height, width, 3)`` uint8 RGB image.
    """
    if not isinstance(snapshot, Snapshot):
        raise TypeError(
            f"snapshot must be a rov_gym.render.Snapshot, got {type(snapshot).__name__}"
        )
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) in pixels, got {size!r}") from None
    _, ImageDraw, _ = _pil()
    s = snapshot
    dt = s.control_period
    n_prev = len(s.reference) - 1
    horizon = horizon_steps(n_prev, dt) * dt
    lay = Layout(width, height, s.pool_depth, horizon, font_size=max(10, min(14, width // 46)))
    img = _background(lay).copy()
    d = ImageDraw.Draw(img)
    left = lay.scale_x + 1

    def clip_pts(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
        return [(x, y) for x, y in pts if left <= x <= width]

    # reference: the past faintly, the preview (what the agent observes) brightly
    past = [
        (lay.x(-(len(s.reference_past) - i) * dt), lay.y(z)) for i, z in enumerate(s.reference_past)
    ]
    past = clip_pts(past + [(lay.now_x, lay.y(s.reference[0]))])
    if len(past) > 1:
        d.line(past, fill=_REF_PAST, width=2)
    preview = clip_pts([(lay.x(i * dt), lay.y(z)) for i, z in enumerate(s.reference)])
    if len(preview) > 1:
        d.line(preview, fill=_REF_PREVIEW, width=2)
    for x, y in preview[1:]:
        d.ellipse([x - 2, y - 2, x + 2, y + 2], fill=_REF_PREVIEW)
    # the vehicle's own recent depths
    pts = clip_pts([(lay.x(t - s.time), lay.y(z)) for t, z in trail if t <= s.time])
    if pts:
        pts.append((lay.now_x, lay.y(s.depth)))
        d.line(pts, fill=_TRAIL, width=2)

    _draw_vehicle(d, lay, s, color)

    # the reference point now: a ring the CG should sit in
    rx, ry = lay.now_x, lay.y(s.reference[0])
    d.ellipse([rx - 6, ry - 6, rx + 6, ry + 6], outline=_REF_PREVIEW, width=2)

    _draw_header(d, lay, s, label, color)
    if s.status:
        big = _font(2 * lay.font_size)
        cy = (lay.surface_y + lay.floor_y) / 2
        d.text(
            (width / 2, cy),
            s.status,
            font=big,
            fill=_WARN,
            anchor="mm",
            stroke_width=2,
            stroke_fill=_HEADER_BG,
        )
    return np.asarray(img, dtype=np.uint8)


def _draw_vehicle(d: Any, lay: Layout, s: Snapshot, color: tuple) -> None:
    ppm = lay.px_per_m
    cx = lay.now_x
    cy = lay.y(
        min(max(s.depth, -1.0), s.pool_depth + 1.0)
    )  # keep a vehicle that left the pool near it
    th = s.pitch

    def world(pts: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
        return [(cx + x * ppm, cy + z * ppm) for x, z in _rotate(pts, th)]

    pos = s.thruster_positions
    frame_z = max(pos[2][2], pos[3][2])
    # open frame: skid under the hull from the aft to the fore vertical thruster
    skid = world([(pos[2][0], frame_z + 0.03), (pos[3][0], frame_z + 0.03)])
    d.line(skid, fill=_FRAME, width=max(2, round(0.04 * ppm)))
    for i in (2, 3):
        d.line(world([(pos[i][0], pos[i][2]), (pos[i][0], frame_z + 0.03)]), fill=_FRAME, width=2)
    # hull: the ellipse of the added-mass spheroid, flattened to an ROV's profile
    a, b = _HULL
    hull = world([(a * math.cos(u), b * math.sin(u)) for u in np.linspace(0, 2 * math.pi, 40)])
    d.polygon(hull, fill=color, outline=_OUTLINE, width=2)
    # camera dome at the nose shows which way is forward
    dome = world(
        [
            (a * 0.82 + 0.07 * math.cos(u), -0.02 + 0.07 * math.sin(u))
            for u in np.linspace(-1.3, 1.3, 12)
        ]
    )
    d.line(dome, fill=_OUTLINE, width=2)
    # thrusters and their thrust: produced as arrows (full length at the limit), command as ticks
    arrow_px = _ARROW_M * ppm
    lim = s.thrust_limit
    for i in range(4):
        xb, zb = pos[i][0], pos[i][2]
        if i < 2:
            zb = (-_SURGE_OFFSET if i == 0 else _SURGE_OFFSET) + 0.0
        ((tx, ty),) = world([(xb, zb)])
        dirx, dirz = THRUSTER_DIRECTIONS[i][0], THRUSTER_DIRECTIONS[i][2]
        ((ux, uz),) = _rotate([(dirx, dirz)], th)
        if i >= 2:
            # the span the arrow can take, faint, so that its scale reads at a glance
            g0 = (tx - ux * arrow_px, ty - uz * arrow_px)
            g1 = (tx + ux * arrow_px, ty + uz * arrow_px)
            d.line([g0, g1], fill=_THRUST_GUIDE, width=1)
            for gx, gy in (g0, g1):
                d.line([gx - uz * 4, gy + ux * 4, gx + uz * 4, gy - ux * 4], fill=_THRUST_GUIDE)
        f = max(-1.0, min(1.0, s.thrust[i] / lim))
        _arrow(d, tx, ty, ux * f * arrow_px, uz * f * arrow_px, _THRUST, 3)
        if s.command is not None and (s.command[i] != 0.0 or s.thrust[i] != 0.0):
            c = max(-1.0, min(1.0, s.command[i] / lim)) * arrow_px
            mx, my = tx + ux * c, ty + uz * c
            d.line([mx - uz * 6, my + ux * 6, mx + uz * 6, my - ux * 6], fill=_COMMAND, width=2)
        r = 0.045 * lay.px_per_m
        d.rectangle([tx - r, ty - r * 0.8, tx + r, ty + r * 0.8], fill=_THRUSTER)
    # the CG, the point whose depth is tracked
    d.ellipse([cx - 3, cy - 3, cx + 3, cy + 3], fill=_OUTLINE)


def _draw_header(d: Any, lay: Layout, s: Snapshot, label: str | None, color: tuple) -> None:
    d.rectangle([0, 0, lay.width, lay.header - 1], fill=_HEADER_BG)
    font = _font(lay.font_size)
    line = lay.font_size + 4
    x0, y0 = 8, 5
    x = x0
    if label:
        d.text((x, y0), label, font=font, fill=color)
        x += d.textlength(label, font=font) + 14
    d.text((x, y0), f"t {s.time:5.1f} s", font=font, fill=_HEADER_TEXT)
    err_cm = 100.0 * s.depth_error
    d.text(
        (x0, y0 + line),
        f"depth {s.depth:5.2f} m   ref {s.depth_ref:5.2f} m   error {err_cm:+6.1f} cm   "
        f"pitch {math.degrees(s.pitch):+5.1f}\N{DEGREE SIGN}",
        font=font,
        fill=_HEADER_TEXT,
    )
    d.text((x0, y0 + 2 * line), "thrust", font=font, fill=_HEADER_DIM)
    x = x0 + d.textlength("thrust ", font=font) + 4
    for i, t in enumerate(s.thrust):
        txt = f"T{i + 1} {t:+6.1f}"
        d.text((x, y0 + 2 * line), txt, font=font, fill=_THRUST if abs(t) > 0.05 else _HEADER_DIM)
        x += d.textlength(txt, font=font) + 10
    d.text((x, y0 + 2 * line), f"N  (limit {s.thrust_limit:g})", font=font, fill=_HEADER_DIM)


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
        steps = horizon_steps(self.env.preview_steps, self.env.control_period)
        self._trail: deque[tuple[int, float, float]] = deque(maxlen=steps + 1)
        self._window: _Window | None = None
        self._headless = False

    def snapshot(self) -> Snapshot:
        """The environment's :class:`Snapshot` now."""
        return Snapshot.from_env(self.env)

    def frame(self) -> np.ndarray:
        """The current frame as a ``(height, width, 3)`` uint8 array."""
        snap = self.snapshot()
        k = int(self.env._k)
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
            fps = self.env.metadata.get("render_fps") or round(1.0 / self.env.control_period)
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
