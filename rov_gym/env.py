"""PoseiBoT-Depth-v0: track an LSPB depth trajectory with PoseiBoT while holding pitch."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rov_gym.config import ACTION_MODES, CURRENT_KEYS, ENV_KWARGS, ConfigAttributes, TaskConfig
from rov_gym.errors import (
    ParameterError,
    ResetNeeded,
    check_actions,
    check_frameskip,
    check_keys,
    check_seed,
)
from rov_gym.kernel import O_REASON, O_REWARD, O_TERMINATED, O_TRUNCATED
from rov_gym.obs import INSTRUMENT_NAMES
from rov_gym.simulation import Simulation
from rov_gym.state import TERMINATION_REASONS, SimState
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import VehicleParams

__all__ = ["ACTION_MODES", "CURRENT_KEYS", "INSTRUMENT_NAMES", "PoseiBoTDepthEnv", "make"]

#: Options ``reset(options=...)`` accepts.
RESET_OPTIONS = ("trajectory",)


class PoseiBoTDepthEnv(ConfigAttributes, gym.Env):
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
    RK4 and a first-order thruster lag by the compiled kernel of
    :mod:`rov_gym.kernel`. Depth is measured by four noisy pressure sensors fused
    as in the paper (:mod:`rov_gym.sensors`).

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
    instruments saturate at the bounds given, which the task never comes near).
    :mod:`rov_gym.obs` names the entries (``obs.DEPTH``, ``obs.preview(n)``, ...):

    | index | entry | bounds | unit |
    |---|---|---|---|
    | 0 | depth estimate from the four pressure sensors | [-1, 6] (wider if the sensors' range is) | m |
    | 1-3 | roll, pitch, yaw (AHRS, noisy) | [-pi, pi] | rad |
    | 4-6 | u, v, w body velocities (noisy) | [-5, 5] | m/s |
    | 7-9 | p, q, r body rates (noisy) | [-10, 10] | rad/s |
    | 10 .. 9+n | the previous action (the agent's own last command, clipped) | [-1, 1] | 1 |
    | 10+n .. | reference depth now and at the next ``preview_steps`` steps | [0, pool_depth] | m |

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
    Truncation when the episode's time (``episode_duration``, default 60 s) has
    run: after ``round(episode_duration / control_period)`` steps (600 by default),
    ``env.unwrapped.n_steps``. ``gym.make`` wraps the env in a ``TimeLimit`` of the same
    number of steps (:class:`EpisodeLimit`, for wrappers that look for one) and leaves
    ``env.spec.max_episode_steps`` ``None``, as the registry's (:func:`make`). Termination when
    the true CG depth leaves ``(0, pool_depth)`` (surfaced or hit the floor) or the
    state becomes non-finite. An episode that terminates on its last step reports both
    flags True, as Gymnasium's ``TimeLimit`` does (truncation means the step limit was
    reached, whatever else happened), so the bare env, ``gym.make``'s, the batched env and
    a ``SyncVectorEnv`` all agree. Stepping an episode that has ended raises
    :class:`~rov_gym.errors.ResetNeeded`: call ``reset()``.

    ## Info
    Every key is present after every ``reset`` and ``step``, with the same type and
    shape (numpy scalars and arrays; the batched env gives the same keys as arrays
    over its sub-envs):

    | key | type | meaning |
    |---|---|---|
    | ``time`` | float64 | episode time ``step * control_period`` (s) |
    | ``step`` | int64 | control steps since the reset |
    | ``depth``, ``pitch`` | float64 | true CG depth (m) and pitch (rad) |
    | ``depth_ref`` | float64 | reference depth now (m) |
    | ``state`` | float64 (12,) | true ``[x y z phi theta psi u v w p q r]`` |
    | ``thrust`` | float64 (4,) | produced thrust T1..T4 (N) |
    | ``current`` | float64 (3,) | earth-frame current ``[V_N, V_E, V_D]`` now (m/s) |
    | ``action_clipped`` | bool, a 0-d array | the action was outside [-1, 1] and was clipped |
    | ``termination_reason`` | int64 | 0 while the episode runs; why it terminated: 1 surfaced, 2 hit the floor, 3 non-finite state (the names: ``rov_gym.TERMINATION_REASONS[code]``) |
    | ``plant_factors`` | float64 (5,) | factors applied to the nominal plant this episode, in the order of ``env.unwrapped.factor_keys`` (``added_mass``, ``damping``, ``buoyancy``, ``center_of_buoyancy``, ``thrust_gain``) |

    Every value is a number or a numeric array, so that tensor-based libraries (TorchRL)
    can read every key; the two codes above are the only ones that need a lookup.
    ``action_clipped`` is a 0-d bool array (``np.array(True)``): it has a ``dtype``, which
    TorchRL's info reader needs, and ``SyncVectorEnv`` batches it into a bool array (a
    ``np.bool_`` scalar would become an object array there, a Python ``bool`` has no
    ``dtype``); ``if info["action_clipped"]:`` works as with a bool.

    ``env.sim_state`` is the same true state as a :class:`~rov_gym.state.SimState`.

    ## Arguments
    - ``vehicle``: :class:`~rov_gym.vehicle.VehicleParams` or a mapping of its fields.
    - ``sensor``: :class:`~rov_gym.sensors.SensorParams` or a mapping of its fields.
    - ``trajectory``: :class:`~rov_gym.trajectory.LSPB` or a mapping of its fields; its
      depths must lie in the pool and within what the pressure sensors can measure
      (``sensor.max_depth`` minus their mounting depth below the CG).
    - ``episode_duration`` (s, default 60; at most 1,000,000 control steps),
      ``control_period`` (s in [0.001, 10], default 0.1: the 10 Hz of the vehicle's
      sensor loop), ``substeps`` (RK4 steps per control period, 1-1000, default 1: the
      fastest mode, roll at about 2.4 rad/s, is resolved with ``omega * h = 0.24``;
      ``tests/test_dynamics.py`` bounds the error).
    - ``action_mode``: ``"vertical"`` or ``"all"``.
    - ``preview_steps``: future reference points in the observation (0-1000, default 20,
      the MPC's prediction horizon).
    - ``depth_weight``, ``pitch_weight``, ``thrust_weight``: reward weights (above), in
      [0, 1e6].
    - ``initial_depth_spread`` (m, [0, 1]), ``initial_angle_spread`` (deg, [0, 30]).
    - ``pool_depth`` (m, default 5: the paper's pool).
    - ``frameskip``: ``1`` only (the default), as Gymnasium's Atari envs define it: the
      number of control periods each action is held for. It is accepted so that
      libraries that pass it (TorchRL's ``GymEnv`` passes ``frameskip=1``) can make the
      env; any other value is refused with a ``TypeError`` saying "unexpected keyword
      argument 'frameskip'", which is how TorchRL learns to repeat actions itself
      (``GymEnv(..., frame_skip=4)``). A longer ``control_period`` holds every action
      longer inside the env. Every other unknown keyword is refused.

    Robustness options (each default leaves the nominal task unchanged):

    - ``current``: ``{"velocity": [V_N, V_E, V_D], "gauss_markov_std": s, "gauss_markov_time": T}``.
      An earth-frame water current (m/s) acting through the relative velocity
      ``nu_r = nu - nu_c`` on the added mass and the damping, in Fossen's full form
      (2011, sec. 10.3; :func:`rov_gym.kernel.derivative`, docs/model.md): a constant
      part ``velocity`` plus, per component, a first-order Gauss-Markov process
      ``b_dot = -b / T + w`` with stationary standard deviation ``s`` (m/s) and
      correlation time ``T`` (s), sampled from its stationary law at reset and updated
      exactly at each control step (held within it). Defaults: zero and no variation.
    - ``mismatch``: plant factors ``{"added_mass", "damping", "buoyancy",
      "center_of_buoyancy", "thrust_gain"}`` in (0, 10]: the simulated plant has these
      parameters scaled, while ``env.vehicle`` (what controllers read as their model)
      stays nominal. Default: none.
    - ``randomize``: relative spreads in [0, 1) for the same keys: at every reset each
      factor is drawn uniformly from ``[1 - s, 1 + s]`` (from ``np_random``) and
      multiplies the ``mismatch`` factor (domain randomization). Default: none.
    - ``random_dive``: ranges ``[lo, hi]`` for ``start_depth``, ``end_depth`` (m),
      ``start_time``, ``duration`` (s) and ``blend_fraction`` (the blend time as a
      fraction of ``duration / 2``): at every reset the dive is drawn uniformly from
      them (from ``np_random``); a key left out keeps ``trajectory``'s value. Default:
      none (every episode dives as ``trajectory``).
    - ``actuation_delay``: time (s, a multiple of ``control_period``, shorter than the
      episode, at most 1000 periods) from an action to the thrusters receiving it; a
      slow controller's measurement-to-actuation delay. Default 0.
    - ``randomize_loop``: ``{"control_period": [lo, hi], "actuation_delay": [lo, hi]}``
      (s; either key may be left out): at every reset the episode's control period is
      drawn uniformly from ``[lo, hi]`` (``1e-3 <= lo <= hi <= 10``, ``lo`` equal to
      ``control_period``, which then sizes the longest episode) and its delay
      uniformly from ``[lo, hi]`` (``0 <= lo <= hi < episode_duration``, replacing
      ``actuation_delay``, rounded to whole periods, at most 1000), from
      ``np_random`` after every other draw; the episode runs
      ``round(episode_duration / dt)`` steps of its period ``dt``
      (:mod:`rov_gym.loop_randomization`). Default: none.

    The simulated plant of the current episode is ``env.plant``, its reference
    ``env.reference`` (the depth at every control step, and the preview past the end).
    ``reset(options={"trajectory": LSPB or mapping})`` dives along another LSPB for
    one episode.

    ## Version History
    - v0 (rov-gym 0.2): ``frameskip=1`` accepted (TorchRL's ``GymEnv``); an episode that
      terminates on its last step is truncated too (``TimeLimit``'s rule); one compiled kernel for the single and the batched env; the
      current acts in Fossen's full form (``M_A nu_c_dot`` included); the thrust term of
      the reward uses the produced thrust (it used the lagged command before, which
      differs when the thrust gain is not 1); ``TimeLimit`` from ``gym.make``; every info
      key at every step.
    - v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self, *, render_mode: str | None = None, frameskip: int = 1, **kwargs: Any
    ) -> None:
        check_frameskip(frameskip)
        # the task's keyword arguments are declared once, by TaskConfig.from_kwargs
        check_keys("PoseiBoT-Depth-v0", kwargs, ENV_KWARGS)
        self.config = config = TaskConfig.from_kwargs(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.metadata = {
            **self.metadata,
            "render_fps": max(1, round(1.0 / config.control_period)),
        }
        self._renderer = None
        self.action_space = spaces.Box(-1.0, 1.0, (config.n_act,), np.float32)
        self.observation_space = spaces.Box(
            config.observation_low.astype(np.float32),
            config.observation_high.astype(np.float32),
            (config.n_obs,),
            np.float32,
        )
        self._sim = Simulation(config, 1)
        self._action = np.zeros((1, config.n_act))
        self._ended: str | None = "call reset() before step()"

    # ------------------------------------------------------ configuration, read-only
    @property
    def plant(self) -> VehicleParams:
        """The simulated plant of the current episode (nominal times mismatch, randomized)."""
        return self._sim.plant(0)

    @property
    def reference(self) -> np.ndarray:
        """Reference depth (m) at every control step of this episode, and the preview after."""
        return self._sim.ref[0]

    @property
    def trajectory(self) -> LSPB:
        """The LSPB of the current episode (``config.trajectory`` unless drawn or set at reset)."""
        return self._sim.trajectories[0]

    @property
    def sim_state(self) -> SimState:
        """The true state now (:class:`~rov_gym.state.SimState`); for analysis and rendering."""
        return self._sim.sim_state(0)

    def set_state(self, state: Any) -> None:
        """Put the vehicle at the true state ``state`` = ``[x y z phi theta psi u v w p q r]``
        (m, rad, m/s, rad/s) now, for analysis, tests and rendering.

        The step counter, the thrusts, the current and the random draws are unchanged;
        the next ``step`` starts from this state (the observation already returned is
        not recomputed).
        """
        from rov_gym.errors import check_array

        x = check_array("state", state, (12,), low=-1e6, high=1e6)
        self._sim.sim[0, :12] = x

    # --------------------------------------------------------------------- API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (see the class docstring); ``options`` may hold ``"trajectory"``."""
        check_seed("reset(seed=...)", seed)
        trajectory = None
        if options is not None:
            check_keys("reset(options=...)", options, RESET_OPTIONS, error=ParameterError)
            if options.get("trajectory") is not None:
                trajectory = LSPB.from_mapping(options["trajectory"])
                self.config.check_dive(trajectory, "options['trajectory']")
        super().reset(seed=None if seed is None else int(seed))
        self._sim.reset([0], [self.np_random], trajectory)
        self._ended = None
        if self.render_mode == "human":
            self.render()
        return self._sim.obs[0].copy(), self._sim.info_one(0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._ended is not None:
            raise ResetNeeded(self._ended)
        a = self._action
        a[0] = check_actions("action", action, self.action_space.shape, self.config.action_mode)
        sim = self._sim
        sim.step_one(a, self.np_random)
        out = sim.out[0]
        if out[O_REASON] < 0.0:  # the kernel refused a non-finite action, changing nothing
            raise ValueError(f"action must be finite, got {np.asarray(action).tolist()}")
        terminated = bool(out[O_TERMINATED])
        truncated = bool(out[O_TRUNCATED])
        info = sim.info_one(0)
        if terminated:
            self._ended = (
                f"the episode ended at step {int(sim.k[0])} "
                f"({TERMINATION_REASONS[int(info['termination_reason'])]}); "
                "call reset()"
            )
        elif truncated:
            self._ended = (
                f"the episode ended at its last step ({self.config.n_steps}, truncated); "
                "call reset()"
            )
        if self.render_mode == "human":
            self.render()
        return sim.obs[0].copy(), float(out[O_REWARD]), terminated, truncated, info

    # ------------------------------------------------------------------ render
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


def _signature() -> inspect.Signature:
    # what inspect and the docs show: the keyword arguments TaskConfig.from_kwargs declares.
    # Why synthesised: __init__ takes **kwargs and hands them to from_kwargs, the options'
    # one declaration, so that a new option is added there alone; help(), IDEs and
    # gym.make's argument check still see every option by name.
    keyword = inspect.Parameter.KEYWORD_ONLY
    task = [
        p.replace(kind=keyword)
        for p in inspect.signature(TaskConfig.from_kwargs).parameters.values()
    ]
    return inspect.Signature(
        [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD), *task,
         inspect.Parameter("render_mode", keyword, default=None, annotation="str | None"),
         inspect.Parameter("frameskip", keyword, default=1, annotation="int")],
        return_annotation="None",
    )  # fmt: skip


PoseiBoTDepthEnv.__init__.__signature__ = _signature()  # type: ignore[attr-defined]


class EpisodeLimit(gym.wrappers.TimeLimit):
    """A ``TimeLimit`` of the env's own episode length that leaves the spec as it is.

    The env truncates itself after ``n_steps`` steps; this wrapper truncates on the same
    step, so that wrappers which look for a ``TimeLimit`` (Gymnasium's
    ``TimeAwareObservation``) find the episode length. Unlike ``TimeLimit`` it does not
    write that length into ``env.spec.max_episode_steps``: the spec stays the registry's
    (``None``), which cannot know the length before the keyword arguments are given, so
    that ``gym.spec(id).max_episode_steps`` and ``gym.make(id, **kwargs).spec
    .max_episode_steps`` agree, and ``gym.make(env.spec)`` adds no second limit.
    """

    @property
    def spec(self) -> gym.envs.registration.EnvSpec | None:
        """The wrapped env's spec, unchanged."""
        return self.env.spec


def make(scenario: str | None = None, **kwargs: Any) -> gym.Env:
    """The entry point of ``gym.make("PoseiBoT-Depth-v0", **kwargs)``.

    ``scenario`` names one of :data:`rov_gym.scenarios.SCENARIOS`; the other keyword
    arguments are merged over its arguments (mappings key by key). Returns the env in an
    :class:`EpisodeLimit` of its own episode length
    (``round(episode_duration / control_period)`` steps, ``env.unwrapped.n_steps``): the
    env's own truncation and the wrapper's fall on the same step, whatever
    ``episode_duration`` and ``control_period`` are, and ``env.spec.max_episode_steps``
    stays ``None``, as ``gym.spec("PoseiBoT-Depth-v0")`` says.
    (``gym.make(..., max_episode_steps=N)`` adds a second, shorter limit on top; its
    ``spec.max_episode_steps`` is then N.)
    """
    if scenario is not None:
        from rov_gym.scenarios import scenario_kwargs

        kwargs = scenario_kwargs(scenario, **kwargs)
    env = PoseiBoTDepthEnv(**kwargs)
    return EpisodeLimit(env, env.config.n_steps)


# gym.make reads the render modes from its entry point's metadata (render_mode=
# "rgb_array_list" then adds a RenderCollection over "rgb_array"): the class's
make.metadata = PoseiBoTDepthEnv.metadata  # type: ignore[attr-defined]
