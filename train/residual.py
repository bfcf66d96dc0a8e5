"""Residual RL: a classical controller's action plus a learned, bounded correction.

:class:`ResidualAction` is a transform of :mod:`rov_gym.wrappers` (registered under that
name when this module is imported, which :mod:`rov_gym.train.agent_io` and
:mod:`rov_gym.train.hyperparams` do). It holds one classical controller per episode of
the batch it acts on, built by :func:`rov_gym.baselines.make_agent` from the base's name
(``pid-ff-kf`` by default, any built-in classical agent, e.g. ``mpc-offset-free``) and
the configuration of the env it acts on, so that the base takes its hover trim, model,
loop and delay from that env exactly as the classical agent of that name does. For the
policy's action ``a`` in [-1, 1] the env receives

``u = clip(u_base + (bound / limit) clip(a, -1, 1), -1, 1)``

(normalized thrust commands; ``bound`` newtons per active thruster at most), so that a
zero correction is the base controller's own action, bit for bit. The policy sees the
env's observation with the last action mapped about the env's hover trim,
``(T_prev - T_trim) / bound`` (the learner's units, as :class:`~rov_gym.wrappers.TrimAction`
does), before the other transforms (``RelativeObservation``, the memory transforms).

An agent directory names the base in ``wrappers.json`` (``{"name": "ResidualAction",
"kwargs": {"base": "pid-ff-kf", "bound": 10.0, ...}}``): a name from a fixed list and
numbers, no code. The base controllers are reset with the episode (``Pipeline.reset``) and
rebuilt for an episode whose control loop differs (``set_loop``: the env's
``randomize_loop``); a loaded agent is rebuilt for each env it is scored on
(:meth:`rov_gym.train.agent_io.LearnedAgent.for_env`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.errors import ParameterError, check_range
from rov_gym.transform import Transform, active_trim

#: The base controllers a residual agent may name by default and allow.
DEFAULT_BASE = "pid-ff-kf"
#: Largest correction bound (N per thruster): the env's own thrust range.
MAX_BOUND = 1e4


class EnvView:
    """What :meth:`rov_gym.baselines.base.EnvConfig.from_env` reads of an env, for a
    :class:`~rov_gym.config.TaskConfig` (the env's configuration without an env)."""

    def __init__(self, config: Any) -> None:
        self.config = config
        self.vehicle = config.vehicle
        self.control_period = config.control_period
        self.action_mode = config.action_mode
        self.preview_steps = config.preview_steps

    @property
    def unwrapped(self) -> EnvView:
        return self


def _check_base(base: Any, params: Any) -> tuple[str, dict]:
    from rov_gym.baselines import AGENT_NAMES

    if not isinstance(base, str) or base not in AGENT_NAMES:
        raise ParameterError(
            f"ResidualAction base must be a classical agent among {list(AGENT_NAMES)}, got {base!r}"
        )
    params = {} if params is None else params
    if not isinstance(params, Mapping) or not all(
        isinstance(k, str) and isinstance(v, (int, float, str, bool)) for k, v in params.items()
    ):
        raise ParameterError(
            f"ResidualAction base_params must map setting names to numbers or strings, "
            f"got {params!r}"
        )
    return base, dict(params)


class ResidualAction(Transform):
    """The base controller's action plus ``bound`` newtons per unit of the policy's action
    (module docstring).

    Parameters
    ----------
    base:
        The classical agent (:data:`rov_gym.baselines.AGENT_NAMES`), default ``pid-ff-kf``.
    base_params:
        Its settings overrides (numbers or strings), as ``make_agent(base, env, **params)``.
    bound:
        The largest correction (N per active thruster), default 10 N; with ``pitch_bound``,
        of the common (heave) mode.
    pitch_bound:
        ``None`` (default): one correction per thruster. A number (N, two active thrusters
        only): the correction in modes, as ``TrimAction``'s ``pitch_scale`` has them,
        ``a[0]`` common to T3 and T4 (``bound`` N per unit) and ``a[1]`` differential
        (``+pitch_bound`` N on T3, ``-pitch_bound`` N on T4 per unit): a small differential
        keeps the policy's errors and exploration from rocking the vehicle in pitch, which
        the base's pitch loop already holds.
    trim, limit, n_act:
        The env's hover trim (N), thrust limit (N) and action size: always those of the env
        the transform is built for (recorded for reference).
    """

    name = "ResidualAction"
    #: Read by Pipeline: ``append(raw, obs)``, ``peek`` for a finished episode, ``reset``.
    appends = True
    #: The observation keeps the env's layout (it comes first, before RelativeObservation).
    keeps_layout = True
    #: The base is built from the env it acts on: a loaded agent is rebuilt for each env.
    from_env = True

    def __init__(self, base: str = DEFAULT_BASE, base_params: Mapping[str, Any] | None = None,
                 bound: float = 10.0, pitch_bound: float | None = None, trim: Any = None,
                 limit: float | None = None, n_act: int | None = None,
                 config: Any = None) -> None:  # fmt: skip
        self.base, self.base_params = _check_base(base, base_params)
        self.bound = check_range("ResidualAction bound", bound, low=0.0, low_inclusive=False,
                                 high=MAX_BOUND, unit="N")  # fmt: skip
        if config is None:
            raise ParameterError(
                "ResidualAction needs the env's config (its base controller is built from it)"
            )
        self.config = config
        self.trim = active_trim(config)
        self.limit = float(config.vehicle.thrust_limit)
        self.n_act = int(config.n_act)
        self.pitch_bound = None
        if pitch_bound is not None:
            self.pitch_bound = check_range("ResidualAction pitch_bound", pitch_bound, low=0.0,
                                           high=MAX_BOUND, unit="N")  # fmt: skip
            if self.n_act != 2:
                raise ParameterError("ResidualAction pitch_bound needs two active thrusters")
        self._make(config)  # a setting the base refuses is refused now, in one line
        self._agents: list = []
        self._loops: list = []  # each row's (control period, delay steps)
        self._base: np.ndarray | None = None  # the base's last actions, per row

    # ------------------------------------------------------------------ the base
    def _make(self, config: Any) -> Any:
        from rov_gym.baselines import make_agent

        try:
            return make_agent(self.base, EnvView(config), **self.base_params)
        except (TypeError, ValueError) as e:
            raise ParameterError(f"ResidualAction base {self.base!r}: {e}") from None

    def _loop_config(self, loop: tuple) -> Any:
        from rov_gym.loop_randomization import episode_config

        nominal = (float(self.config.control_period), int(self.config.delay_steps))
        if loop == nominal and not self.config.randomize_loop:
            return self.config
        return episode_config(self.config, loop[0], loop[1])

    def _rows(self, n: int) -> None:
        if len(self._agents) != n:  # a new batch shape: new episodes
            nominal = (float(self.config.control_period), int(self.config.delay_steps))
            self._agents = [self._make(self.config) for _ in range(n)]
            self._loops = [nominal] * n
            self._base = None

    def base_agents(self) -> list:
        """The base controllers, one per episode of the batch (a single episode: one)."""
        return list(self._agents)

    # ------------------------------------------------------------------ Transform
    def kwargs(self) -> dict:
        out = {"base": self.base, "base_params": dict(self.base_params), "bound": self.bound,
               "trim": self.trim.tolist(), "limit": self.limit, "n_act": self.n_act}  # fmt: skip
        if self.pitch_bound is not None:
            out["pitch_bound"] = self.pitch_bound
        return out

    def reset(self, mask: Any = None) -> None:
        """Episode start (all episodes, or those of the bool ``mask``): the bases reset."""
        if mask is None:
            rows = range(len(self._agents))
        else:
            m = np.asarray(mask, dtype=bool).reshape(-1)
            if m.size != len(self._agents):
                self._agents, self._base = [], None
                return
            rows = np.flatnonzero(m).tolist()
        for i in rows:
            self._agents[i].reset()

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        """The episodes' own loops: a base whose loop changed is rebuilt for it."""
        dt = np.asarray(control_period, dtype=np.float64).reshape(-1)
        delay = np.broadcast_to(np.asarray(delay_steps, dtype=np.int64).reshape(-1), dt.shape)
        self._rows(dt.size)
        for i, loop in enumerate(zip(dt.tolist(), delay.tolist(), strict=True)):
            loop = (float(loop[0]), int(loop[1]))
            if loop != self._loops[i]:
                self._agents[i] = self._make(self._loop_config(loop))
                self._loops[i] = loop

    def _mapped(self, obs: np.ndarray) -> np.ndarray:
        out = np.array(obs, dtype=np.float32, copy=True)
        last = out[..., O.last_action(self.n_act)].astype(np.float64) * self.limit
        out[..., O.last_action(self.n_act)] = (last - self.trim) / self.bound
        return out

    def append(self, raw: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """The base acts on the env's observation ``raw`` (its state moves one step); the
        observation goes on with its last action in the learner's units."""
        raw = np.asarray(raw)
        rows = raw.reshape(-1, raw.shape[-1])
        self._rows(rows.shape[0])
        base = np.empty((rows.shape[0], self.n_act))
        for i, agent in enumerate(self._agents):
            action, _ = agent.predict(rows[i])
            base[i] = np.asarray(action, dtype=np.float64).reshape(-1)
        self._base = base.reshape(raw.shape[:-1] + (self.n_act,))
        return self._mapped(obs)

    def peek(self, raw: np.ndarray, obs: np.ndarray, index: int) -> np.ndarray:
        """A finished episode's last observation, the bases left as they are."""
        return self._mapped(obs)

    def action(self, action: np.ndarray) -> np.ndarray:
        if self._base is None:
            raise ParameterError("ResidualAction acts after an observation: none was seen yet")
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        if a.shape != self._base.shape:
            raise ParameterError(
                f"ResidualAction: an action of shape {a.shape} for observations of a batch "
                f"of shape {self._base.shape[:-1]}"
            )
        if self.pitch_bound is None:
            correction = self.bound * a
        else:
            common, diff = self.bound * a[..., :1], self.pitch_bound * a[..., 1:2]
            correction = np.concatenate([common + diff, common - diff], axis=-1)
        return np.clip(self._base + correction / self.limit, -1.0, 1.0).astype(np.float32)

    def __deepcopy__(self, memo: dict) -> ResidualAction:
        # a copy acts on episodes of its own: its base controllers are new ones
        out = copy.copy(self)
        out._agents, out._loops, out._base = [], [], None
        return out


def register() -> None:
    """Make ``ResidualAction`` a transform that hyperparameter files and agent
    directories may name (:data:`rov_gym.wrappers.TRANSFORMS`)."""
    from rov_gym import wrappers

    wrappers.TRANSFORMS.setdefault(ResidualAction.name, ResidualAction)
    if not hasattr(wrappers, "ResidualActionWrapper"):
        wrappers.ResidualActionWrapper = wrappers._single(ResidualAction.name)


register()
