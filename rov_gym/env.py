"""PoseiBoT-Depth-v0: track an LSPB depth trajectory with PoseiBoT while holding pitch."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rov_gym.errors import ParameterError, check_range
from rov_gym.sensors import DepthSensorArray, SensorParams
from rov_gym.simulator import Integrator
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import MISMATCH_FIELDS, VehicleParams, check_factors, perturb

#: Names of the observation entries before the action and the reference preview.
INSTRUMENT_NAMES = ("depth", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r")
ACTION_MODES = {"vertical": (2, 3), "all": (0, 1, 2, 3)}
_DEG = 180.0 / math.pi
_BLOCK = 64  # steps of random draws taken from np_random at once
CURRENT_KEYS = ("velocity", "gauss_markov_std", "gauss_markov_time")


class PoseiBoTDepthEnv(gym.Env):
    """Depth tracking with the PoseiBoT ROV (Molero, Dunia, Cappelletto, Fernandez).

    ## Description
    PoseiBoT is an 85 kg underwater vehicle with four thrusters: T1 and T2
    push along its longitudinal axis (surge and yaw), T3 and T4 along its
    vertical axis (heave and pitch). The task is the paper's simulation test:
    follow a depth reference that is a linear segment with parabolic blends
    (LSPB, Fig. 5) while keeping roll, pitch and yaw at zero. The plant is the
    paper's 6-DOF nonlinear model (eqs. 1-5: rigid body and added mass inertia,
    Coriolis, restoring forces) plus the linear and quadratic damping a real
    vehicle has (see :class:`~rov_gym.vehicle.VehicleParams`), integrated with
    RK4 and a first-order thruster lag. Depth is measured by four noisy
    pressure sensors fused as in the paper (:mod:`rov_gym.sensors`).

    ## Action Space
    ``Box(-1, 1, (n,), float32)``: normalized thrust commands. ``action_mode="vertical"``
    (default, the paper's depth test) gives ``n = 2``, commands for ``[T3, T4]``;
    ``action_mode="all"`` gives ``n = 4`` for ``[T1, T2, T3, T4]``. Command ``a``
    asks thruster ``i`` for ``a * thrust_limit`` newtons (default 100 N) along its
    axis (T3, T4 positive = pushing down along z_b); the thruster produces it
    after a first-order lag (default time constant 0.1 s). Unused thrusters are
    held at 0 N. Out-of-range commands are clipped to [-1, 1] and
    ``info["action_clipped"]`` is True; a non-finite action or one of the wrong
    shape raises ``ValueError``.

    ## Observation Space
    ``Box(low, high, (10 + n + preview_steps + 1,), float32)``, only what the vehicle's
    instruments and the mission plan provide (angles wrapped to [-pi, pi); the other
    instruments saturate at the bounds given, which the task never comes near):

    | index | entry | bounds | unit |
    |---|---|---|---|
    | 0 | depth estimate from the four pressure sensors | [-1, 6] | m |
    | 1-3 | roll, pitch, yaw (AHRS, noisy) | [-pi, pi] | rad |
    | 4-6 | u, v, w body velocities (noisy) | [-5, 5] | m/s |
    | 7-9 | p, q, r body rates (noisy) | [-10, 10] | rad/s |
    | 10 .. 9+n | the previous action (the agent's own last command) | [-1, 1] | 1 |
    | 10+n .. | reference depth now and at the next ``preview_steps`` steps | [0, pool_depth] | m |

    The true state, the reference and the produced thrusts are in ``info``.

    ## Rewards
    With the true depth error ``e = z - z_ref`` (m), the true pitch ``theta``
    in degrees and the produced thrusts ``T_i`` (N) at the end of the step,

    ``reward = -(depth_weight * e^2 + pitch_weight * theta_deg^2 + thrust_weight * sum_i T_i^2)``

    with defaults 100 m^-2, 0.04 deg^-2 and 0.01 N^-2: 10 cm of depth error,
    5 degrees of pitch and 10 N on one thruster each cost 1. The mean of this
    cost over an episode is the leaderboard's task cost, so that the reward is
    what the leaderboard ranks. On termination (leaving the pool) the reward
    also carries ``-depth_weight * 1 m^2`` for every remaining step, so that
    leaving early never pays.

    ## Starting State
    The vehicle starts at rest at the reference's start depth plus a uniform
    offset in ``[-initial_depth_spread, initial_depth_spread]`` m, with roll and
    pitch uniform in ``[-initial_angle_spread, initial_angle_spread]`` degrees,
    zero yaw and zero thrust.

    ## Episode End
    Truncation when the episode's time (``episode_duration``, default 60 s)
    has run. Termination when the true CG depth leaves ``(0, pool_depth)``
    (surfaced or hit the floor) or the state becomes non-finite;
    ``info["termination_reason"]`` says which.

    ## Arguments
    - ``vehicle``: :class:`~rov_gym.vehicle.VehicleParams` or a mapping of its fields.
    - ``sensor``: :class:`~rov_gym.sensors.SensorParams` or a mapping of its fields.
    - ``trajectory``: :class:`~rov_gym.trajectory.LSPB` or a mapping of its fields.
    - ``episode_duration`` (s, default 60), ``control_period`` (s, default 0.1: the
      10 Hz of the vehicle's sensor loop), ``substeps`` (RK4 steps per control
      period, default 1: the fastest mode, roll at about 2.4 rad/s, is resolved
      with ``omega * h = 0.24``; ``tests/test_simulator.py`` bounds the error).
    - ``action_mode``: ``"vertical"`` or ``"all"``.
    - ``preview_steps``: future reference points in the observation (default 20, the
      MPC's prediction horizon).
    - ``depth_weight``, ``pitch_weight``, ``thrust_weight``: reward weights (above).
    - ``initial_depth_spread`` (m), ``initial_angle_spread`` (deg).
    - ``pool_depth`` (m, default 5: the paper's pool).

    Robustness options (each default leaves the nominal task unchanged):

    - ``current``: ``{"velocity": [V_N, V_E, V_D], "gauss_markov_std": s, "gauss_markov_time": T}``.
      An earth-frame water current (m/s) acting through the relative velocity
      ``nu_r = nu - nu_c`` on added-mass Coriolis and damping (Fossen 2011, ch. 10):
      a constant part ``velocity`` plus, per component, a first-order Gauss-Markov
      process ``b_dot = -b / T + w`` with stationary standard deviation ``s`` (m/s) and
      correlation time ``T`` (s), sampled from its stationary law at reset and updated
      exactly at each control step (held within it). Defaults: zero and no variation.
    - ``mismatch``: plant factors ``{"added_mass", "damping", "buoyancy",
      "center_of_buoyancy", "thrust_gain"}`` in (0, 10]: the simulated plant has these
      parameters scaled, while ``env.vehicle`` (what controllers read as their model)
      stays nominal. Default: none.
    - ``randomize``: relative spreads in [0, 1) for the same keys: at every reset each
      factor is drawn uniformly from ``[1 - s, 1 + s]`` (from ``np_random``) and
      multiplies the ``mismatch`` factor (domain randomization). Default: none.
    - ``actuation_delay``: time (s, a multiple of ``control_period``, shorter than the
      episode) from an action to the thrusters receiving it; a slow controller's
      measurement-to-actuation delay. Default 0.

    The simulated plant of the current episode is ``env.plant``; ``info["plant_factors"]``
    (at reset) lists the factors applied.

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        vehicle: VehicleParams | Mapping[str, Any] | None = None,
        sensor: SensorParams | Mapping[str, Any] | None = None,
        trajectory: LSPB | Mapping[str, Any] | None = None,
        episode_duration: float = 60.0,
        control_period: float = 0.1,
        substeps: int = 1,
        action_mode: str = "vertical",
        preview_steps: int = 20,
        depth_weight: float = 100.0,
        pitch_weight: float = 0.04,
        thrust_weight: float = 0.01,
        initial_depth_spread: float = 0.05,
        initial_angle_spread: float = 1.0,
        pool_depth: float = 5.0,
        current: Mapping[str, Any] | None = None,
        mismatch: Mapping[str, float] | None = None,
        randomize: Mapping[str, float] | None = None,
        actuation_delay: float = 0.0,
        render_mode: str | None = None,
    ) -> None:
        self.vehicle = VehicleParams.from_mapping(vehicle)
        self.sensor = SensorParams.from_mapping(sensor)
        self.trajectory = LSPB.from_mapping(trajectory)
        self.control_period = check_range(
            "control_period", control_period, low=0.0, low_inclusive=False, high=10.0, unit="s"
        )
        if (
            not isinstance(substeps, (int, np.integer))
            or isinstance(substeps, bool)
            or substeps < 1
        ):
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
        if action_mode not in ACTION_MODES:
            raise ParameterError(
                f"action_mode must be one of {sorted(ACTION_MODES)}, got {action_mode!r}"
            )
        if (
            not isinstance(preview_steps, (int, np.integer))
            or isinstance(preview_steps, bool)
            or preview_steps < 0
        ):
            raise ParameterError(f"preview_steps must be an integer >= 0, got {preview_steps!r}")
        self.pool_depth = check_range(
            "pool_depth", pool_depth, low=0.0, low_inclusive=False, unit="m"
        )
        self.episode_duration = check_range(
            "episode_duration", episode_duration, low=self.control_period, unit="s"
        )
        for name, depth in (
            ("trajectory.start_depth", self.trajectory.start_depth),
            ("trajectory.end_depth", self.trajectory.end_depth),
        ):
            if not 0.0 < depth < self.pool_depth:
                raise ParameterError(
                    f"{name} must lie in (0, pool_depth) = (0, {self.pool_depth}) m, got {depth}"
                )
        self.depth_weight = check_range("depth_weight", depth_weight, low=0.0)
        self.pitch_weight = check_range("pitch_weight", pitch_weight, low=0.0)
        self.thrust_weight = check_range("thrust_weight", thrust_weight, low=0.0)
        self.initial_depth_spread = check_range(
            "initial_depth_spread", initial_depth_spread, low=0.0, high=1.0, unit="m"
        )
        self.initial_angle_spread = check_range(
            "initial_angle_spread", initial_angle_spread, low=0.0, high=30.0, unit="deg"
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self.control_period))}
        self._renderer = None
        self.current = self._check_current(current)
        self.mismatch = check_factors("mismatch", mismatch or {}, 0.0, 10.0, False, True)
        self.randomize = check_factors("randomize", randomize or {}, 0.0, 1.0, True, False)
        self.actuation_delay = check_range("actuation_delay", actuation_delay, low=0.0, unit="s")
        delay_steps = self.actuation_delay / self.control_period
        if abs(delay_steps - round(delay_steps)) > 1e-9 * max(1.0, delay_steps):
            raise ParameterError(
                f"actuation_delay must be a multiple of control_period ({self.control_period} s), "
                f"got {actuation_delay!r}"
            )
        if self.actuation_delay >= self.episode_duration:
            raise ParameterError(
                f"actuation_delay must be shorter than episode_duration ({self.episode_duration} s), "
                f"got {actuation_delay!r}"
            )
        self._delay_steps = int(round(delay_steps))
        self.substeps = int(substeps)
        self.action_mode = action_mode
        self.preview_steps = int(preview_steps)

        self.n_steps = max(1, int(round(self.episode_duration / self.control_period)))
        self._active = ACTION_MODES[action_mode]
        n_act = len(self._active)
        ref_slice = slice(10 + n_act, 10 + n_act + self.preview_steps + 1)
        times = self.control_period * np.arange(self.n_steps + self.preview_steps + 1)
        self.reference = self.trajectory(times)[0]  # z_ref at every control step (m)
        self.reference.setflags(write=False)
        self._ref_list = self.reference.tolist()  # float indexing without numpy scalars

        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self._action_shape = (n_act,)
        n_obs = 10 + n_act + self.preview_steps + 1
        bound = [6.0, math.pi, math.pi, math.pi] + [5.0] * 3 + [10.0] * 3 + [1.0] * n_act
        high = np.array(bound + [self.pool_depth] * (self.preview_steps + 1))
        low = -high
        low[0], low[ref_slice] = -1.0, 0.0
        self.observation_space = spaces.Box(
            low.astype(np.float32), high.astype(np.float32), (n_obs,), np.float32
        )

        self.plant = perturb(self.vehicle, self.mismatch)
        self._integrator = Integrator(
            self.plant, self.control_period, self.substeps, active=self._active
        )
        self._plant_factors = dict.fromkeys(MISMATCH_FIELDS, 1.0) | self.mismatch
        cm = self.current or {}
        self._gm_std = cm.get("gauss_markov_std", 0.0)
        self._gm_decay = (
            math.exp(-self.control_period / cm["gauss_markov_time"]) if self._gm_std > 0.0 else 0.0
        )
        self._gm_drive = self._gm_std * math.sqrt(1.0 - self._gm_decay**2)
        self._gm = [0.0, 0.0, 0.0]
        self._current_now: tuple | None = None
        self._queue: list = []
        self._n_normals = 13 + (3 if self._gm_std > 0.0 else 0)
        self._depth_sensors = DepthSensorArray(self.sensor)
        self._thrust_limit = float(self.vehicle.thrust_limit)
        self._thrust_gain = float(self.plant.thrust_gain)
        self._termination_penalty = self.depth_weight * 1.0
        self._nonfinite_cost = (
            self.depth_weight * self.pool_depth**2
            + self.pitch_weight * 180.0**2
            + self.thrust_weight * 4 * self._thrust_limit**2
        )
        self._state: tuple = (0.0,) * 12
        self._thrust = [0.0, 0.0, 0.0, 0.0]
        self._k = 0

    @staticmethod
    def _check_current(current: Mapping[str, Any] | None) -> dict | None:
        if current is None:
            return None
        if not isinstance(current, Mapping):
            raise ParameterError(
                f"current must be a mapping with keys {CURRENT_KEYS}, got {current!r}"
            )
        unknown = sorted(set(current) - set(CURRENT_KEYS))
        if unknown:
            raise ParameterError(
                f"current has unknown keys {unknown}; allowed: {list(CURRENT_KEYS)}"
            )
        velocity = np.asarray(current.get("velocity", (0.0, 0.0, 0.0)), dtype=float)
        if (
            velocity.shape != (3,)
            or not np.all(np.isfinite(velocity))
            or np.abs(velocity).max() > 5
        ):
            raise ParameterError(
                "current.velocity must be 3 finite earth-frame components [V_N, V_E, V_D] "
                f"within +-5 m/s, got {current.get('velocity')!r}"
            )
        std = check_range(
            "current.gauss_markov_std",
            current.get("gauss_markov_std", 0.0),
            low=0.0,
            high=5.0,
            unit="m/s",
        )
        time = check_range(
            "current.gauss_markov_time",
            current.get("gauss_markov_time", 60.0),
            low=0.0,
            low_inclusive=False,
            unit="s",
        )
        return {
            "velocity": tuple(velocity.tolist()),
            "gauss_markov_std": std,
            "gauss_markov_time": time,
        }

    def render(self) -> np.ndarray | None:
        """Draw the current state (see :mod:`rov_gym.render`); needs ``rov-gym[render]``."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human' "
                'to gym.make("PoseiBoT-Depth-v0", render_mode=...)'
            )
            return None
        if self._renderer is None:
            from rov_gym.render import Renderer  # optional dependency, imported on first use

            self._renderer = Renderer(self)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers
    def _draws(self) -> tuple[list, list | None]:
        """The step's random draws: 13 standard normals (16 with a varying current), and 8
        uniforms if sensors are faulty.

        Drawn from ``np_random`` in blocks of ``_BLOCK`` steps, which is cheaper than
        a call per step and keeps the stream a pure function of the seed.
        """
        if self._draw_i >= _BLOCK:
            rng = self.np_random
            self._normals = rng.standard_normal((_BLOCK, self._n_normals)).tolist()
            self._uniforms = (
                rng.random((_BLOCK, 8)).tolist() if self._depth_sensors.faulty else None
            )
            self._draw_i = 0
        i = self._draw_i
        self._draw_i = i + 1
        return self._normals[i], None if self._uniforms is None else self._uniforms[i]

    def _observe(self, state: tuple, last_action: list) -> np.ndarray:
        s = self.sensor
        noise, uniform = self._draws()
        if self._gm_std > 0.0:  # advance the current's Gauss-Markov part to the next step
            g, d, e = self._gm, self._gm_decay, self._gm_drive
            self._gm = [
                d * g[0] + e * noise[13],
                d * g[1] + e * noise[14],
                d * g[2] + e * noise[15],
            ]
            self._set_current()
        phi, theta = state[3], state[4]
        depth = self._depth_sensors.read(state[2], phi, theta, noise, uniform)
        sa, sr, sv = s.attitude_noise_std, s.rate_noise_std, s.velocity_noise_std
        pi, two_pi = math.pi, 2.0 * math.pi
        # instruments saturate at the space's bounds (reached only far outside the task);
        # angles wrap to [-pi, pi) as an AHRS reports them (written out: no calls)
        roll = phi + sa * noise[4]
        pitch = theta + s.pitch_bias + sa * noise[5]
        yaw = state[5] + sa * noise[6]
        u = state[6] + sv * noise[7]
        v = state[7] + sv * noise[8]
        w = state[8] + sv * noise[9]
        p = state[9] + sr * noise[10]
        q = state[10] + sr * noise[11]
        r = state[11] + sr * noise[12]
        values = [
            depth if -1.0 <= depth <= 6.0 else (-1.0 if depth < -1.0 else 6.0),
            roll if -pi <= roll < pi else (roll + pi) % two_pi - pi,
            pitch if -pi <= pitch < pi else (pitch + pi) % two_pi - pi,
            yaw if -pi <= yaw < pi else (yaw + pi) % two_pi - pi,
            u if -5.0 <= u <= 5.0 else (-5.0 if u < -5.0 else 5.0),
            v if -5.0 <= v <= 5.0 else (-5.0 if v < -5.0 else 5.0),
            w if -5.0 <= w <= 5.0 else (-5.0 if w < -5.0 else 5.0),
            p if -10.0 <= p <= 10.0 else (-10.0 if p < -10.0 else 10.0),
            q if -10.0 <= q <= 10.0 else (-10.0 if q < -10.0 else 10.0),
            r if -10.0 <= r <= 10.0 else (-10.0 if r < -10.0 else 10.0),
        ]
        values += last_action
        values += self._ref_list[self._k : self._k + self.preview_steps + 1]
        return np.array(values, dtype=np.float32)

    def _info(self, clipped: bool = False) -> dict[str, Any]:
        s = self._state
        return {
            "time": self._k * self.control_period,
            "depth": s[2],
            "depth_ref": self._ref_list[self._k],
            "pitch": s[4],
            "state": np.array(s),
            "thrust": np.array(
                self._thrust
                if self._thrust_gain == 1.0
                else [t * self._thrust_gain for t in self._thrust]
            ),
            "action_clipped": clipped,
        }

    # --------------------------------------------------------------------- API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        u = rng.uniform(-1.0, 1.0, 3).tolist()
        ang = self.initial_angle_spread / _DEG
        z0 = self._ref_list[0] + self.initial_depth_spread * u[0]
        self._state = (0.0, 0.0, z0, ang * u[1], ang * u[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._thrust = [0.0, 0.0, 0.0, 0.0]
        self._k = 0
        if self.randomize:
            keys = sorted(self.randomize)  # a fixed order: the draws don't depend on dict order
            draws = rng.uniform(-1.0, 1.0, len(keys)).tolist()
            factors = dict(self.mismatch)
            for key, d in zip(keys, draws):
                factors[key] = factors.get(key, 1.0) * (1.0 + self.randomize[key] * d)
            self.plant = perturb(self.vehicle, factors)
            self._integrator = Integrator(
                self.plant, self.control_period, self.substeps, active=self._active
            )
            self._thrust_gain = float(self.plant.thrust_gain)
            self._plant_factors = dict.fromkeys(MISMATCH_FIELDS, 1.0) | factors
        if self.current is not None:
            self._gm = rng.standard_normal(3).tolist() if self._gm_std > 0.0 else [0.0] * 3
            self._gm = [self._gm_std * g for g in self._gm]
            self._set_current()
        self._queue = [[0.0, 0.0, 0.0, 0.0] for _ in range(self._delay_steps)]
        self._depth_sensors.reset(z0, self._state[3], self._state[4])
        self._draw_i = _BLOCK  # draw a fresh block at the first observation
        self._last_action = [0.0] * len(self._active)
        info = self._info()
        info["plant_factors"] = dict(self._plant_factors)
        obs = self._observe(self._state, self._last_action)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _set_current(self) -> None:
        v = self.current["velocity"]
        g = self._gm
        self._current_now = (v[0] + g[0], v[1] + g[1], v[2] + g[2])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = (
            action
            if type(action) is np.ndarray and action.dtype.kind == "f"
            else np.asarray(action, dtype=np.float64)
        )
        if a.shape != self._action_shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape} ({self.action_mode!r} mode: "
                f"{'[T3, T4]' if self.action_mode == 'vertical' else '[T1, T2, T3, T4]'}), "
                f"got shape {a.shape}"
            )
        if self._k >= self.n_steps:
            raise RuntimeError(
                f"the episode ended at its last step ({self.n_steps}, truncated); call reset()"
            )
        values = a.tolist()
        clipped = False
        command = [0.0, 0.0, 0.0, 0.0]
        limit = self._thrust_limit
        for j, (i, v) in enumerate(zip(self._active, values)):
            if not -1.0 <= v <= 1.0:
                if not math.isfinite(v):
                    raise ValueError(f"action must be finite, got {values}")
                v = 1.0 if v > 1.0 else -1.0
                values[j] = v
                clipped = True
            command[i] = v * limit
        self._last_action = values
        if self._delay_steps:
            self._queue.append(command)
            command = self._queue.pop(0)

        state = self._integrator.step(self._state, self._thrust, command, self._current_now)
        self._thrust = self._integrator.thrust_after(self._thrust, command)
        self._k += 1
        z, theta = state[2], state[4]
        terminated = False
        reason = None
        if not math.isfinite(sum(state)):  # any nan or inf makes the sum non-finite
            terminated, reason = True, "non-finite state"
            state = self._state  # keep the last finite state for the observation
            reward = -self._nonfinite_cost
        else:
            e = z - self._ref_list[self._k]
            t = self._thrust
            th = theta * _DEG
            reward = -(
                self.depth_weight * e * e
                + self.pitch_weight * th * th
                + self.thrust_weight * (t[0] * t[0] + t[1] * t[1] + t[2] * t[2] + t[3] * t[3])
            )
            if z <= 0.0:
                terminated, reason = True, "surfaced"
            elif z >= self.pool_depth:
                terminated, reason = True, "hit the floor"
        if terminated:
            reward -= self._termination_penalty * (self.n_steps - self._k)
        self._state = state
        truncated = self._k >= self.n_steps and not terminated
        obs = self._observe(state, values)
        info = self._info(clipped)
        if terminated:
            info["termination_reason"] = reason
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, truncated, info
