"""What one frame of PoseiBoT-Depth-v0 shows, as data: :class:`Snapshot` (no Pillow needed).

A frame is a pure function of a snapshot (:func:`rov_gym.render_draw.draw_frame`), so
that recorded episodes, and several agents' episodes side by side
(:mod:`rov_gym.eval.video`), are drawn exactly as the live environment is
(:mod:`rov_gym.render`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rov_gym.state import TERMINATION_REASONS
from rov_gym.vehicle import PAPER_THRUSTER_POSITIONS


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
            The ``info`` of the last step; its ``"termination_reason"``, if any
            (a code, or a name), becomes the snapshot's ``status``. Without it, a depth outside the
            pool gives the status ``"surfaced"`` or ``"hit the floor"``.
        past_steps : int, optional
            How many earlier reference points to keep (default: as many as the
            frame shows, see :func:`horizon_steps`).
        """
        base = getattr(env, "unwrapped", env)
        if not all(hasattr(base, a) for a in ("sim_state", "reference", "config")):
            raise TypeError(
                "Snapshot.from_env needs a PoseiBoT-Depth-v0 env (rov_gym.PoseiBoTDepthEnv), "
                f"got {type(base).__name__}"
            )
        sim = base.sim_state
        config = base.config
        k = sim.step
        state = sim.state
        reference = base.reference
        dt = float(config.control_period)
        n_prev = int(config.preview_steps)
        n_past = horizon_steps(n_prev, dt) if past_steps is None else int(past_steps)
        limit = float(config.vehicle.thrust_limit)
        command = sim.command
        status = ""
        reason = None if info is None else info.get("termination_reason")
        if reason is not None and not isinstance(reason, str):
            reason = TERMINATION_REASONS[int(reason)]
        if reason:
            status = str(reason)
        elif state[2] <= 0.0:  # the env's termination rules, for a render without info
            status = "surfaced"
        elif state[2] >= config.pool_depth:
            status = "hit the floor"
        return cls(
            time=sim.time,
            depth=state[2],
            pitch=state[4],
            thrust=tuple(sim.thrust),
            reference=reference[k : k + n_prev + 1],
            reference_past=reference[max(0, k - n_past) : k],
            command=command,
            control_period=dt,
            pool_depth=config.pool_depth,
            thrust_limit=limit,
            thruster_positions=config.vehicle.thruster_positions,
            status=status,
        )


def horizon_steps(preview_steps: int, control_period: float) -> int:
    """Control steps shown on each side of the vehicle: the preview, and at least 2 s."""
    return max(int(preview_steps), int(math.ceil(2.0 / control_period - 1e-9)))


def trail_of(snapshots: Sequence[Snapshot]) -> list[tuple[float, float]]:
    """The ``(time, depth)`` trail of a recorded episode, for :func:`draw_frame`."""
    return [(s.time, s.depth) for s in snapshots]
