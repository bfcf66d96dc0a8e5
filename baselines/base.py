"""The agent shape every controller of the project shares, and its running statistics.

An agent is anything with stable-baselines3's ``predict`` and a ``reset``; the
evaluation, the leaderboard and the reproduction scripts need nothing else, so a
PD, an MPC and a trained policy are scored by the same code.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rov_gym import obs as obs_layout
from rov_gym.baselines.settings import AgentSettings, own_keywords
from rov_gym.config import ACTION_MODES
from rov_gym.sensors import SensorParams

#: Relative excess over the thrust limit below which a command counts as at the limit, not
#: beyond it (a QP solution on its bound may exceed it by a few units in the last place).
CLIP_TOLERANCE = 1e-9


@runtime_checkable
class Agent(Protocol):
    """What every agent offers (classical or learned).

    ``predict`` takes one observation of the env (1-D float array) and returns the
    action (float32 array in the env's action space) and a recurrent state (``None``
    for the classical agents), exactly like stable-baselines3's ``predict``.
    ``episode_start`` (True at the first step of an episode) resets the agent's
    memory as :meth:`reset` does. Agents act on the observation only, never on the
    true state in the env's ``info``.
    """

    def predict(
        self, observation: np.ndarray, state: Any = None,
        episode_start: Any = None, deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...  # fmt: skip

    def reset(self) -> None: ...


@dataclass
class AgentStats(Mapping):
    """Counts and solve times of a controller since construction (or :meth:`clear`).

    Read like a dict (``stats["fallbacks"]``, ``dict(stats)``); the solve-time
    figures are derived from the recorded per-step times (seconds).
    """

    steps: int = 0
    """Calls of ``predict``."""
    solves: int = 0
    """Optimisation problems (QP or linear solve) attempted."""
    failures: int = 0
    """Solves that failed or returned an inaccurate or constraint-violating result."""
    fallbacks_shifted: int = 0
    """Steps that applied the previous plan shifted by one step after a failure."""
    fallbacks_pd: int = 0
    """Steps that applied the PD fallback (no usable previous plan)."""
    clipped: int = 0
    """Steps whose command had to be clipped to the thrust limits (a constraint violation
    of the optimiser's output, or the sum of MPC and PD exceeding the limits)."""
    max_violation: float = 0.0
    """Largest amount (N) by which a command exceeded a thrust limit before clipping."""
    solve_times: list = field(default_factory=list)
    """Wall time (s) of each solve, including building its data."""

    @property
    def fallbacks(self) -> int:
        """All fallback steps (shifted plan or PD)."""
        return self.fallbacks_shifted + self.fallbacks_pd

    def _summary(self) -> dict[str, Any]:
        t = np.asarray(self.solve_times, dtype=float)
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "solve_times"}
        out["fallbacks"] = self.fallbacks
        out["solve_time_total"] = float(t.sum()) if t.size else 0.0
        out["solve_time_median"] = float(np.median(t)) if t.size else math.nan
        out["solve_time_p99"] = float(np.percentile(t, 99)) if t.size else math.nan
        return out

    def __getitem__(self, key: str) -> Any:
        if key == "solve_times":
            return list(self.solve_times)
        summary = self._summary()
        if key not in summary:
            raise KeyError(f"{key!r}; known: {sorted(summary) + ['solve_times']}")
        return summary[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._summary())

    def __len__(self) -> int:
        return len(self._summary())

    def as_dict(self) -> dict[str, Any]:
        """The counts and solve-time figures as plain JSON-serializable values."""
        return self._summary()

    def clear(self) -> None:
        """Zero every count and forget the solve times."""
        for f in fields(self):
            setattr(self, f.name, [] if f.name == "solve_times" else type(getattr(self, f.name))())


def single_observation(observation: Any, expected: int) -> np.ndarray:
    """The observation as a 1-D float64 array of length ``expected``, or a clear error.

    A 2-D batch of exactly one observation (a one-env VecEnv) is accepted as well, and the
    agents then return a batch of one action; the classical agents keep per-episode memory
    (derivative, integral, thrust estimate), so larger batches are refused rather than
    silently mixed.
    """
    obs = np.asarray(observation, dtype=np.float64)
    if obs.ndim == 2 and obs.shape[0] == 1:
        obs = obs[0]
    if obs.ndim != 1 or obs.shape[0] != expected:
        raise ValueError(
            f"observation must have shape ({expected},) (or (1, {expected})) for this env, "
            f"got shape {obs.shape}; the classical agents take one observation at a time"
        )
    if not np.all(np.isfinite(obs)):
        raise ValueError(f"observation must be finite, got {obs.tolist()}")
    return obs


def starts_episode(episode_start: Any) -> bool:
    """Whether stable-baselines3's ``episode_start`` flag (bool or 1-element array) is set."""
    if episode_start is None:
        return False
    return bool(np.any(np.asarray(episode_start)))


@dataclass(frozen=True)
class EnvConfig:
    """The task configuration a controller is built from: configuration, never state.

    Built by :meth:`from_env` from ``env.unwrapped`` (its :class:`~rov_gym.config.TaskConfig`);
    everything else an agent uses comes from the observations. A controller whose model is
    another vehicle (an identified plant) is built from :meth:`with_vehicle`'s copy.
    """

    vehicle: Any
    """The nominal :class:`~rov_gym.vehicle.VehicleParams` (the agent's model)."""
    control_period: float
    """Seconds between two actions."""
    thrust_limit: float
    """Largest thrust per thruster (N); action 1 asks for this."""
    action_mode: str
    """``"vertical"`` (actions for T3, T4) or ``"all"`` (T1..T4)."""
    preview_steps: int
    """Future reference points in the observation."""
    n_act: int
    """Action size."""
    n_obs: int
    """Observation size."""
    active: tuple
    """Indices (into T1..T4) of the thrusters the actions command."""
    sensor: SensorParams = field(default_factory=SensorParams)
    """The task's sensor model (an oracle's knowledge; the filters use the nominal one)."""
    delay_steps: int = 0
    """Control periods from an action to the thrusters (the task's ``actuation_delay``)."""
    cruise_speed: float = 0.0
    """|cruise velocity| (m/s) of the task's dive (0 when it has none)."""
    cost_weights: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """The task cost's ``(depth_weight, pitch_weight, thrust_weight)`` (the reward's)."""
    pool_depth: float = math.inf
    """Depth of the pool's floor (m): the episode ends at the surface and at the floor."""

    @classmethod
    def from_env(cls, env: Any) -> EnvConfig:
        """Read the configuration of ``env`` (a PoseiBoT-Depth env, wrapped or not)."""
        u = getattr(env, "unwrapped", env)
        missing = [
            a
            for a in ("vehicle", "control_period", "action_mode", "preview_steps")
            if not hasattr(u, a)
        ]
        if missing:
            raise TypeError(
                f"the classical agents need a PoseiBoT-Depth env; {type(u).__name__} lacks "
                f"{missing}"
            )
        if u.action_mode not in ACTION_MODES:
            raise ValueError(
                f"action_mode must be one of {sorted(ACTION_MODES)}, got {u.action_mode!r}"
            )
        active = ACTION_MODES[u.action_mode]
        n_act = len(active)
        task = getattr(u, "config", None)
        sensor = getattr(task, "sensor", None)
        delay = float(getattr(task, "actuation_delay", 0.0) or 0.0)
        cruise = getattr(getattr(task, "trajectory", None), "cruise_velocity", 0.0)
        return cls(
            vehicle=u.vehicle,
            control_period=float(u.control_period),
            thrust_limit=float(u.vehicle.thrust_limit),
            action_mode=u.action_mode,
            preview_steps=int(u.preview_steps),
            n_act=n_act,
            n_obs=obs_layout.size(n_act, int(u.preview_steps)),
            active=active,
            sensor=sensor if isinstance(sensor, SensorParams) else SensorParams(),
            delay_steps=int(round(delay / float(u.control_period))),
            cruise_speed=abs(float(cruise or 0.0)),
            pool_depth=float(getattr(task, "pool_depth", math.inf)),
            cost_weights=tuple(
                float(getattr(task, k, 0.0))
                for k in ("depth_weight", "pitch_weight", "thrust_weight")
            ),
        )

    @classmethod
    def of(cls, source: Any) -> EnvConfig:
        """``source`` itself when it is an :class:`EnvConfig`, else :meth:`from_env` of it."""
        return source if isinstance(source, cls) else cls.from_env(source)

    def with_vehicle(self, vehicle: Any) -> EnvConfig:
        """The same task with ``vehicle`` as the controller's model (an identified plant).

        The thrust limit is the model's (an identified thrust gain scales it, so that
        commands stay in the thrusters' units).
        """
        return replace(self, vehicle=vehicle, thrust_limit=float(vehicle.thrust_limit))

    def reference(self, obs: np.ndarray, n: int) -> np.ndarray:
        """Reference depths now and at the next ``n`` steps (m), held at the last preview value."""
        ref = obs[obs_layout.preview(self.n_act)]
        if n + 1 <= ref.size:
            return ref[: n + 1].copy()
        return np.concatenate([ref, np.full(n + 1 - ref.size, ref[-1])])

    def previous_command(self, obs: np.ndarray) -> np.ndarray:
        """The previous action as thrusts T1..T4 (N) (unused thrusters 0)."""
        out = np.zeros(4)
        out[list(self.active)] = obs[obs_layout.last_action(self.n_act)] * self.thrust_limit
        return out

    def action(self, thrust: np.ndarray) -> np.ndarray:
        """Thrusts T1..T4 (N) as the env's normalized float32 action, clipped to [-1, 1]."""
        a = np.clip(np.asarray(thrust)[list(self.active)] / self.thrust_limit, -1.0, 1.0)
        return a.astype(np.float32)


class ThrustAgent:
    """Shared ``predict`` of the classical agents: thrusts in newtons to a normalized action.

    A subclass sets ``config`` (:class:`EnvConfig`) and ``stats`` (:class:`AgentStats`)
    and implements ``thrust(obs) -> T1..T4 (N)`` and ``reset()``.
    """

    config: EnvConfig
    stats: AgentStats
    #: The agent's name (``make_agent``'s) and its settings type (a subclass of
    #: :class:`~rov_gym.baselines.settings.AgentSettings`).
    name: str = ""
    settings_class: type[AgentSettings] = AgentSettings

    def build_settings(self, settings: Any, overrides: Mapping[str, Any]) -> Any:
        """``settings`` with the keyword ``overrides``, validated: :meth:`AgentSettings.build`
        for this agent's settings type, naming the agent and its own keywords in errors."""
        return self.settings_class.build(
            settings, overrides, agent=self.name, extra=own_keywords(type(self))
        )

    def thrust(self, obs: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def reset(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def predict(
        self, observation: np.ndarray, state: Any = None,
        episode_start: Any = None, deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:  # fmt: skip
        """The action for one observation (stable-baselines3 signature); ``state`` is unused."""
        if starts_episode(episode_start):
            self.reset()
        obs = single_observation(observation, self.config.n_obs)
        thrust = self.thrust(obs)
        self.stats.steps += 1
        excess = float(np.max(np.abs(thrust)) - self.config.thrust_limit)
        if excess > CLIP_TOLERANCE * self.config.thrust_limit:  # not a solver's last ulp
            self.stats.clipped += 1
            self.stats.max_violation = max(self.stats.max_violation, excess)
        action = self.config.action(thrust)
        # a (1, n) batch (a one-env VecEnv) gets a (1, n_act) batch back, as stable-baselines3 does
        return (action[None] if np.ndim(observation) == 2 else action), state
