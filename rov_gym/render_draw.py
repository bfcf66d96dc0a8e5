"""Drawing a frame of PoseiBoT-Depth-v0 from a :class:`~rov_gym.render_snapshot.Snapshot`:
the colours, the layout and :func:`draw_frame` (Pillow, imported when a frame is drawn).

What the frame shows is described in :mod:`rov_gym.render`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import error

from rov_gym.render_snapshot import Snapshot, horizon_steps
from rov_gym.vehicle import PAPER_SPHEROID, THRUSTER_DIRECTIONS

#: Body points (m, x forward, z down) to frame points (px).
_ToFrame = Callable[[Iterable[tuple[float, float]]], list[tuple[float, float]]]

#: Frame size (width, height) in pixels of ``env.render()``.
DEFAULT_SIZE = (640, 480)
#: Body colour of the vehicle (RGB); :func:`draw_frame` uses no other pixel of this colour.
VEHICLE_COLOR = (255, 184, 28)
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
_THRUST_GUIDE = (104, 136, 164)
_COMMAND = (255, 255, 255)
_WARN = (255, 96, 84)
_CG_LIGHT = (250, 250, 250)
_LEGEND_BG = (12, 30, 56)
#: Every flat colour a frame is drawn with (for video palettes).
FRAME_COLORS = (
    VEHICLE_COLOR,
    _HEADER_BG,
    _HEADER_TEXT,
    _HEADER_DIM,
    _AIR,
    _FLOOR,
    _FLOOR_EDGE,
    _SCALE_BG,
    _SCALE_TEXT,
    _REF_PREVIEW,
    _REF_PAST,
    _TRAIL,
    _OUTLINE,
    _FRAME,
    _THRUSTER,
    _THRUST,
    _THRUST_GUIDE,
    _WARN,
    _CG_LIGHT,
    _LEGEND_BG,
)

#: Body half-length and half-height (m) drawn for the hull: the M_r spheroid of rov_gym.vehicle.
_HULL = (PAPER_SPHEROID.a, PAPER_SPHEROID.b * 0.62)
#: Largest arrow (thrust_limit) as a length in metres at the vehicle's scale.
_ARROW_M = 0.8


def arrow_length(thrust: float, thrust_limit: float) -> float:
    """Signed length of a thrust arrow as a fraction of the full one (at ``thrust_limit``).

    The length grows with the square root of ``|thrust| / thrust_limit``: holding
    depth takes a few newtons of a 100 N thruster, which a linear scale would draw
    as a dot, while full thrust still reaches the full length.
    """
    f = min(abs(thrust) / thrust_limit, 1.0)
    return math.copysign(math.sqrt(f), thrust) if f > 0.0 else 0.0


#: T1 and T2 sit port and starboard at the same x and z: one hides the other in a side
#: view, so they are drawn this far (m) above and below their true height.
_SURGE_OFFSET = 0.045


def _pil() -> tuple[Any, Any, Any]:
    """Pillow's Image, ImageDraw and ImageFont, or Gymnasium's DependencyNotInstalled."""
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as e:
        raise error.DependencyNotInstalled(
            f"Rendering PoseiBoT-Depth-v0 needs Pillow, which is not installed: run `{_INSTALL}`"
        ) from e
    return Image, ImageDraw, ImageFont


# ----------------------------------------------------------------------------- layout
#: Frames are drawn at this many times their size and then reduced, which smooths
#: the lines Pillow draws without antialiasing.
SUPERSAMPLE = 2


@dataclass(frozen=True)
class Layout:
    """Where things go in a frame of ``width x height`` pixels.

    Depth maps to rows linearly (:meth:`y`): the surface at ``surface_y``, the
    floor at ``floor_y``. Time relative to now maps to columns (:meth:`x`): now
    at ``now_x``, ``horizon`` seconds on either side. The vehicle is drawn with
    ``px_per_m`` in both directions, to the same scale as the depths.
    """

    width: int
    height: int
    pool_depth: float
    horizon: float
    """Seconds shown on each side of the vehicle."""
    unit: int = 1
    """Pixels per pixel of the final frame (``SUPERSAMPLE`` while drawing)."""
    font_size: int = field(init=False)
    header: int = field(init=False)
    surface_y: int = field(init=False)
    floor_y: int = field(init=False)
    scale_x: int = field(init=False)
    now_x: float = field(init=False)
    px_per_m: float = field(init=False)
    px_per_s: float = field(init=False)

    def __post_init__(self) -> None:
        u = self.unit
        w, h = self.width // u, self.height // u
        if w < 240 or h < 200:
            raise ValueError(f"frame size must be at least 240 x 200 pixels, got {w} x {h}")
        font = max(10, min(14, w // 46)) * u
        header = 3 * (font + 4 * u) + 8 * u
        surface = header + max(10, h // 30) * u
        floor = self.height - max(14, h // 22) * u
        scale_x = 3 * font
        now_x = scale_x + 0.46 * (self.width - scale_x)
        for name, v in (
            ("font_size", font),
            ("header", header),
            ("surface_y", surface),
            ("floor_y", floor),
            ("scale_x", scale_x),
            ("now_x", now_x),
            ("px_per_m", (floor - surface) / self.pool_depth),
            ("px_per_s", (self.width - 12 * u - now_x) / self.horizon),
        ):
            object.__setattr__(self, name, v)

    def y(self, depth: float) -> float:
        """Row (px) of a depth (m)."""
        return self.surface_y + depth * self.px_per_m

    def x(self, dt: float) -> float:
        """Column (px) of a time ``dt`` (s) relative to now."""
        return self.now_x + dt * self.px_per_s


def frame_layout(snapshot: Snapshot, size: tuple[int, int] = DEFAULT_SIZE) -> Layout:
    """The layout :func:`draw_frame` uses for ``snapshot`` at ``size``, in final-frame pixels."""
    return _layout(snapshot, size, 1)


def _layout(s: Snapshot, size: tuple[int, int], unit: int) -> Layout:
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) in pixels, got {size!r}") from None
    horizon = horizon_steps(len(s.reference) - 1, s.control_period) * s.control_period
    return Layout(width * unit, height * unit, s.pool_depth, horizon, unit)


# ---------------------------------------------------------------------------- drawing
_CACHE: dict[tuple, Any] = {}
_CACHE_SIZE = 24  # fonts, backgrounds and legends of a few frame sizes


def _remember(key: tuple, value: Any) -> Any:
    """Keep ``value`` in the drawing cache, dropping the oldest entry when it is full."""
    while len(_CACHE) >= _CACHE_SIZE:
        del _CACHE[next(iter(_CACHE))]
    _CACHE[key] = value
    return value


def _font(size: int) -> Any:
    key = ("font", size)
    if key not in _CACHE:
        _, _, ImageFont = _pil()
        try:
            _remember(key, ImageFont.load_default(size=size))
        except (TypeError, AttributeError):  # Pillow < 10.1 has only the bitmap font
            _remember(key, ImageFont.load_default())
    return _CACHE[key]


def _mix(a: tuple, b: tuple, t: float) -> tuple:
    return tuple(int(round(x + (y - x) * t)) for x, y in zip(a, b, strict=True))


def _water(lay: Layout, depth: float) -> tuple:
    return _mix(_WATER_TOP, _WATER_BOTTOM, min(max(depth / lay.pool_depth, 0.0), 1.0))


def _background(lay: Layout) -> Any:
    """The static part of a frame (air, water, floor, depth scale), drawn once per layout."""
    key = ("bg", lay)
    if key in _CACHE:
        return _CACHE[key]
    Image, ImageDraw, _ = _pil()
    w, h, u = lay.width, lay.height, lay.unit
    rows = np.arange(h)
    t = np.clip((rows - lay.surface_y) / max(1.0, lay.floor_y - lay.surface_y), 0.0, 1.0)
    top, bottom = np.array(_WATER_TOP, float), np.array(_WATER_BOTTOM, float)
    col = top + (bottom - top) * t[:, None]
    col[rows < lay.surface_y] = _AIR
    col[rows >= lay.floor_y] = _FLOOR
    img = Image.fromarray(np.repeat(col.round().astype(np.uint8)[:, None, :], w, axis=1))
    d = ImageDraw.Draw(img)
    font = _font(lay.font_size - u)
    d.rectangle([0, lay.header, lay.scale_x - 1, h], fill=_SCALE_BG)
    step = 0.5 if lay.pool_depth <= 8 else 1.0
    for i in range(int(math.floor(lay.pool_depth / step + 1e-9)) + 1):
        z = i * step
        y = round(lay.y(z))
        major = abs(z - round(z)) < 1e-9
        if 0 < z < lay.pool_depth and major:
            d.line([lay.scale_x, y, w, y], fill=_mix(_water(lay, z), _GRID, 0.14), width=u)
        tick = (8 if major else 4) * u
        d.line([lay.scale_x - tick, y, lay.scale_x - 1, y], fill=_SCALE_TEXT, width=u)
        if major:
            d.text((lay.scale_x - 11 * u, y), f"{z:g}", font=font, fill=_SCALE_TEXT, anchor="rm")
    d.text((lay.scale_x // 2, h - 3 * u), "m", font=font, fill=_HEADER_DIM, anchor="md")
    d.line([lay.scale_x, lay.surface_y, w, lay.surface_y], fill=(240, 248, 252), width=2 * u)
    d.line([lay.scale_x, lay.floor_y, w, lay.floor_y], fill=_FLOOR_EDGE, width=2 * u)
    # the 'now' column, where the vehicle and the current reference are
    now = round(lay.now_x)
    for y in range(lay.surface_y + 4 * u, lay.floor_y - 2 * u, 8 * u):
        d.line([now, y, now, y + 3 * u], fill=_mix(_water(lay, 1.0), _GRID, 0.3), width=u)
    _remember(key, img)
    return img


def _rotate(pts: Iterable[tuple[float, float]], pitch: float) -> list[tuple[float, float]]:
    """Body (x_b forward, z_b down) to world (x forward, z down) in the x-z plane.

    A positive pitch raises the nose: ``z = -x_b sin(theta) + z_b cos(theta)``.
    """
    c, s = math.cos(pitch), math.sin(pitch)
    return [(xb * c + zb * s, -xb * s + zb * c) for xb, zb in pts]


def _arrow(
    d: Any, x0: float, y0: float, dx: float, dy: float, color: tuple, width: int, u: int
) -> None:
    length = math.hypot(dx, dy)
    if length < 1.5 * u:
        return
    ux, uy = dx / length, dy / length
    head = min(10.0 * u, 0.6 * length)
    bx, by = x0 + dx - ux * head, y0 + dy - uy * head
    d.line([x0, y0, bx, by], fill=color, width=width)
    px, py = -uy * head * 0.55, ux * head * 0.55
    d.polygon([(x0 + dx, y0 + dy), (bx + px, by + py), (bx - px, by - py)], fill=color)


def _visible(lay: Layout, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points (px) right of the depth scale and inside the frame."""
    left = lay.scale_x + lay.unit
    return [(x, y) for x, y in pts if left <= x <= lay.width]


def _draw_reference(d: Any, lay: Layout, s: Snapshot) -> None:
    """The reference: its past faintly, its preview (what the agent observes) brightly."""
    u, dt = lay.unit, s.control_period
    n_past = len(s.reference_past)
    past = [(lay.x(-(n_past - i) * dt), lay.y(z)) for i, z in enumerate(s.reference_past)]
    past = _visible(lay, past + [(lay.now_x, lay.y(s.reference[0]))])
    if len(past) > 1:
        d.line(past, fill=_REF_PAST, width=u, joint="curve")
    preview = _visible(lay, [(lay.x(i * dt), lay.y(z)) for i, z in enumerate(s.reference)])
    if len(preview) > 1:
        d.line(preview, fill=_REF_PREVIEW, width=2 * u, joint="curve")
    r = 2.2 * u
    for x, y in preview[1:]:
        d.ellipse([x - r, y - r, x + r, y + r], fill=_REF_PREVIEW)


def _draw_trail(d: Any, lay: Layout, s: Snapshot, trail: Sequence[tuple[float, float]]) -> None:
    """The vehicle's own recent depths ``trail`` ((time, depth), s and m), up to now."""
    pts = _visible(lay, [(lay.x(t - s.time), lay.y(z)) for t, z in trail if t < s.time])
    if pts:
        d.line(pts + [(lay.now_x, lay.y(s.depth))], fill=_TRAIL, width=2 * lay.unit,
               joint="curve")  # fmt: skip


def _draw_status(d: Any, lay: Layout, status: str) -> None:
    """The episode's status (why it ended), large, across the middle of the pool."""
    cy = (lay.surface_y + lay.floor_y) / 2
    d.text(
        (lay.width / 2, cy),
        status,
        font=_font(2 * lay.font_size),
        fill=_WARN,
        anchor="mm",
        stroke_width=2 * lay.unit,
        stroke_fill=_HEADER_BG,
    )


def _checked_frame(snapshot: Any, color: Any) -> tuple[int, int, int]:
    """``color`` as ints; a ``TypeError`` for a snapshot that is not a :class:`Snapshot`, a
    ``ValueError`` for a colour that is not an RGB tuple of 0..255."""
    if not isinstance(snapshot, Snapshot):
        raise TypeError(
            f"snapshot must be a rov_gym.render.Snapshot, got {type(snapshot).__name__}"
        )
    color = tuple(int(c) for c in color)
    if len(color) != 3 or not all(0 <= c <= 255 for c in color):
        raise ValueError(f"color must be an (r, g, b) tuple of 0..255, got {color!r}")
    return color


def draw_frame(
    snapshot: Snapshot,
    *,
    trail: Sequence[tuple[float, float]] = (),
    size: tuple[int, int] = DEFAULT_SIZE,
    label: str | None = None,
    color: tuple[int, int, int] = VEHICLE_COLOR,
    legend: bool | None = None,
) -> np.ndarray:
    """Draw one frame of the pool, the vehicle, its reference and its thrust.

    Parameters
    ----------
    snapshot : Snapshot
        The vehicle and task at the frame's time.
    trail : sequence of (time, depth)
        Earlier depths of the vehicle (s, m), drawn as a line to the left of it;
        points outside the frame's time window are left out.
    size : (width, height)
        Frame size in pixels (at least 240 x 200).
    label : str, optional
        A name shown in the header (for example the agent's), in ``color``.
    color : RGB tuple
        Body colour of the vehicle (default :data:`VEHICLE_COLOR`).
    legend : bool, optional
        Draw the key to the symbols in the lower right corner (default: when the
        frame is at least 560 px wide).

    Returns
    -------
    numpy.ndarray
        ``(height, width, 3)`` uint8 RGB image.
    """
    color = _checked_frame(snapshot, color)
    Image, ImageDraw, _ = _pil()
    s = snapshot
    lay = _layout(s, size, SUPERSAMPLE)
    u = lay.unit
    img = _background(lay).copy()
    d = ImageDraw.Draw(img)
    _draw_reference(d, lay, s)
    _draw_trail(d, lay, s, trail)

    _draw_vehicle(d, lay, s, color)

    # the reference point now: the ring the CG should sit in
    rx, ry, r = lay.now_x, lay.y(s.reference[0]), 6.5 * u
    d.ellipse([rx - r, ry - r, rx + r, ry + r], outline=_REF_PREVIEW, width=2 * u)

    if legend if legend is not None else lay.width >= 560 * u:
        tile, corner = _legend_tile(lay, len(s.reference) - 1)
        img.paste(tile, corner)
    _draw_header(d, lay, s, label, color)
    if s.status:
        _draw_status(d, lay, s.status)
    out = img.reduce(u) if u > 1 else img
    return np.asarray(out, dtype=np.uint8)


def _draw_vehicle(d: Any, lay: Layout, s: Snapshot, color: tuple) -> None:
    """The hull, frame and thrusters at the true depth and pitch, with the thrust arrows."""
    u, ppm = lay.unit, lay.px_per_m
    cx = lay.now_x
    # a vehicle that has left the pool is drawn just outside it
    cy = lay.y(min(max(s.depth, -1.0), s.pool_depth + 1.0))
    th = s.pitch

    def world(pts: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
        return [(cx + x * ppm, cy + z * ppm) for x, z in _rotate(pts, th)]

    _draw_hull(d, world, s.thruster_positions, color, u)
    # thrusters: ducts at Table I's positions; produced thrust as arrows, command as ticks
    for i in range(4):
        _draw_thruster(d, world, s, i, _ARROW_M * ppm, u)
    _cg_mark(d, cx, cy, 4.5 * u, th)


def _draw_hull(d: Any, world: _ToFrame, pos: Sequence, color: tuple, u: int) -> None:
    """The open frame, the hull and the camera dome; ``world`` maps body points (m, x
    forward, z down) to the frame (px), ``pos`` holds the thrusters' positions (m)."""
    skid_z = max(pos[2][2], pos[3][2]) + 0.05
    # open frame: a skid under the hull between the vertical thrusters, and their struts
    d.line(world([(pos[2][0], skid_z), (pos[3][0], skid_z)]), fill=_FRAME, width=3 * u)
    for i in (2, 3):
        d.line(world([(pos[i][0], 0.0), (pos[i][0], skid_z)]), fill=_FRAME, width=2 * u)
    # hull: the profile of the added-mass spheroid, flattened like an ROV's
    a, b = _HULL
    ring = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
    d.polygon(
        world([(a * math.cos(v), b * math.sin(v)) for v in ring]),
        fill=color,
        outline=_OUTLINE,
        width=2 * u,
    )
    # camera dome at the nose: shows which way is forward
    arc = np.linspace(-1.2, 1.2, 14)
    d.line(
        world([(a + 0.045 * math.cos(v) - 0.02, 0.05 * math.sin(v)) for v in arc]),
        fill=_OUTLINE,
        width=2 * u,
    )


def _draw_thruster(d: Any, world: _ToFrame, s: Snapshot, i: int, arrow_px: float, u: int) -> None:
    """Thruster ``i``: its duct (vertical ones), its produced thrust as an arrow of at most
    ``arrow_px`` px, its command as a tick."""
    pos, lim = s.thruster_positions, s.thrust_limit
    xb, zb = pos[i][0], pos[i][2]
    vertical = i >= 2
    if vertical:
        hx, hz = 0.065, 0.035
        d.polygon(world([(xb - hx, zb - hz), (xb + hx, zb - hz), (xb + hx, zb + hz),
                         (xb - hx, zb + hz)]), fill=_THRUSTER)  # fmt: skip
    else:
        # T1 (port) and T2 (starboard) sit at the CG's height, one behind the other in
        # a side view: their ducts are left out, their arrows drawn just above and below
        zb = -_SURGE_OFFSET if i == 0 else _SURGE_OFFSET
    ((tx, ty),) = world([(xb, zb)])
    ((ux, uy),) = _rotate([(THRUSTER_DIRECTIONS[i][0], THRUSTER_DIRECTIONS[i][2])], s.pitch)
    if vertical:
        _draw_thrust_guide(d, (tx, ty), (ux, uy), arrow_px, u)
    f = arrow_length(s.thrust[i], lim) * arrow_px
    _arrow(d, tx, ty, ux * f, uy * f, _THRUST, 3 * u, u)
    if s.command is not None and (s.command[i] != 0.0 or s.thrust[i] != 0.0):
        c = arrow_length(s.command[i], lim) * arrow_px
        mx, my, m = tx + ux * c, ty + uy * c, 6 * u
        d.line([mx - uy * m, my + ux * m, mx + uy * m, my - ux * m], fill=_COMMAND, width=2 * u)


def _draw_thrust_guide(
    d: Any, at: tuple[float, float], direction: tuple[float, float], arrow_px: float, u: int
) -> None:
    """A thrust arrow's span, faint: ticks at the limit and at a tenth of it, either way
    along the unit ``direction`` from ``at`` (px)."""
    (tx, ty), (ux, uy) = at, direction
    g0 = (tx - ux * arrow_px, ty - uy * arrow_px)
    g1 = (tx + ux * arrow_px, ty + uy * arrow_px)
    d.line([g0, g1], fill=_THRUST_GUIDE, width=u)
    for sign in (-1.0, 1.0):
        for frac, m in ((1.0, 4 * u), (arrow_length(0.1, 1.0), 2 * u)):
            gx = tx + sign * ux * frac * arrow_px
            gy = ty + sign * uy * frac * arrow_px
            d.line(
                [gx - uy * m, gy + ux * m, gx + uy * m, gy - ux * m],
                fill=_THRUST_GUIDE,
                width=u,
            )


def _cg_mark(d: Any, cx: float, cy: float, r: float, pitch: float = 0.0) -> None:
    """The centre-of-gravity symbol (quartered circle): the point whose depth is tracked."""
    box = [cx - r, cy - r, cx + r, cy + r]
    d.ellipse(box, fill=_CG_LIGHT)
    rot = -math.degrees(pitch)
    d.pieslice(box, rot, rot + 90, fill=_OUTLINE)
    d.pieslice(box, rot + 180, rot + 270, fill=_OUTLINE)
    d.ellipse(box, outline=_OUTLINE, width=max(1, round(r / 4)))


def _r1(value: float) -> float:
    """Rounded to 0.1 without a negative zero (so that -0.04 prints as +0.0)."""
    return round(value, 1) + 0.0


def _legend_tile(lay: Layout, n_prev: int) -> tuple[Any, tuple[int, int]]:
    """The key to the symbols, drawn once per layout, and where it goes."""
    key = ("legend", lay, n_prev)
    if key not in _CACHE:
        _, ImageDraw, _ = _pil()
        canvas = _background(lay).copy()
        box = _draw_legend(ImageDraw.Draw(canvas), lay, n_prev)
        _remember(key, (canvas.crop(box), box[:2]))
    return _CACHE[key]


def _draw_legend(d: Any, lay: Layout, n_prev: int) -> tuple[int, int, int, int]:
    u = lay.unit
    font = _font(lay.font_size - 2 * u)
    rows = (
        ("preview", f"reference, next {n_prev} steps"),
        ("past", "reference, past"),
        ("trail", "depth, past"),
        ("ring", "reference now"),
        ("cg", "centre of gravity"),
        ("arrow", "thrust (length ~ sqrt, full at limit)"),
        ("tick", "thrust command"),
    )
    line = lay.font_size + 2 * u
    width = 30 * u + max(d.textlength(t, font=font) for _, t in rows) + 10 * u
    height = len(rows) * line + 8 * u
    x1, y1 = lay.width - 8 * u, lay.floor_y - 8 * u
    x0, y0 = int(x1 - width), int(y1 - height)
    d.rounded_rectangle([x0, y0, x1, y1], radius=5 * u, fill=_LEGEND_BG)
    for i, (kind, text) in enumerate(rows):
        y = y0 + 4 * u + (i + 0.5) * line
        a, b = x0 + 8 * u, x0 + 26 * u
        m = (a + b) / 2
        if kind == "preview":
            d.line([a, y, b, y], fill=_REF_PREVIEW, width=2 * u)
            for x in (a + 3 * u, m, b - 3 * u):
                d.ellipse([x - 2 * u, y - 2 * u, x + 2 * u, y + 2 * u], fill=_REF_PREVIEW)
        elif kind == "past":
            d.line([a, y, b, y], fill=_REF_PAST, width=u)
        elif kind == "trail":
            d.line([a, y, b, y], fill=_TRAIL, width=2 * u)
        elif kind == "ring":
            r = 5 * u
            d.ellipse([m - r, y - r, m + r, y + r], outline=_REF_PREVIEW, width=2 * u)
        elif kind == "cg":
            _cg_mark(d, m, y, 4.5 * u)
        elif kind == "arrow":
            _arrow(d, a, y, b - a, 0.0, _THRUST, 3 * u, u)
        else:
            d.line([m, y - 6 * u, m, y + 6 * u], fill=_COMMAND, width=2 * u)
        d.text((x0 + 32 * u, y), text, font=font, fill=_HEADER_TEXT, anchor="lm")
    return x0, y0, x1 + 1, y1 + 1


def _draw_header(d: Any, lay: Layout, s: Snapshot, label: str | None, color: tuple) -> None:
    u = lay.unit
    d.rectangle([0, 0, lay.width, lay.header - 1], fill=_HEADER_BG)
    font = _font(lay.font_size)
    line = lay.font_size + 4 * u
    x0, y0 = 8 * u, 5 * u
    x = x0
    if label:
        d.text((x, y0), label, font=font, fill=color)
        x += d.textlength(label, font=font) + 14 * u
    d.text((x, y0), f"t {s.time:5.1f} s", font=font, fill=_HEADER_TEXT)
    err_cm, pitch_deg = _r1(100.0 * s.depth_error), _r1(math.degrees(s.pitch))
    d.text(
        (x0, y0 + line),
        f"depth {s.depth:5.2f} m   ref {s.depth_ref:5.2f} m   error {err_cm:+6.1f} cm"
        f"   pitch {pitch_deg:+5.1f}\N{DEGREE SIGN}",
        font=font,
        fill=_HEADER_TEXT,
    )
    y = y0 + 2 * line
    d.text((x0, y), "thrust", font=font, fill=_HEADER_DIM)
    x = x0 + d.textlength("thrust", font=font) + 12 * u
    for i, t in enumerate(s.thrust):
        txt = f"T{i + 1} {_r1(t):+6.1f}"
        d.text((x, y), txt, font=font, fill=_THRUST if abs(t) >= 0.05 else _HEADER_DIM)
        x += d.textlength(txt, font=font) + 10 * u
    d.text((x, y), f"N  (limit {s.thrust_limit:g})", font=font, fill=_HEADER_DIM)
