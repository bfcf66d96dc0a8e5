"""PoseiBoT-Depth-v0 for N vehicles at once: a native batched ``gymnasium.vector.VectorEnv``.

``gym.make_vec("PoseiBoT-Depth-v0", num_envs=N)`` (the default vectorization mode for
this id, or ``vectorization_mode="vector_entry_point"``) returns a
:class:`PoseiBoTDepthVectorEnv`. It steps all N vehicles through the same compiled
kernel as the single env (:mod:`rov_gym.kernel`, :mod:`rov_gym.simulation`); this
module adds what a batched env needs: the batched spaces, the autoreset modes,
per-sub-env seeding, infos in ``SyncVectorEnv``'s layout, and Gymnasium's
``call``/``get_attr``/``set_attr``.

Equivalence with the single env
-------------------------------
Sub-env ``i`` of a batch reset with ``seed=s`` is the single env reset with
``seed=s + i`` (the convention of ``SyncVectorEnv``): the same observations, rewards,
flags and info values, bit for bit. Every sub-env owns its ``np.random.Generator`` and
consumes it exactly as the single env consumes ``np_random`` (the order is in
:mod:`rov_gym.simulation`), and both envs step through the one kernel.
``tests/test_vector.py`` checks the equivalence over seeds, scenarios and autoresets.

Autoreset
---------
Gymnasium 1.x semantics, chosen with ``autoreset_mode`` (``metadata["autoreset_mode"]``):
``"next_step"`` (default, as ``SyncVectorEnv``): the step after a sub-env terminated
or truncated resets it, ignores its action and returns its first observation with
reward 0 and both flags False; ``"same_step"``: a finishing sub-env is reset in the
same call, its last observation and info are in ``info["final_obs"]`` and
``info["final_info"]``; ``"disabled"``: the caller resets finished sub-envs with
``reset(options={"reset_mask": mask})`` before stepping them again.
Infos follow ``SyncVectorEnv``'s layout: ``info[key]`` is an array over sub-envs and
``info["_" + key]`` says which sub-envs have the key (all of them: every key is there
at every step, see ``PoseiBoTDepthEnv``'s docstring).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from rov_gym.config import ENV_KWARGS, MAX_STEPS, ConfigAttributes, TaskConfig
from rov_gym.errors import (
    MAX_RESET_SEED,
    ParameterError,
    check_actions,
    check_frameskip,
    check_int,
    check_keys,
    check_memory,
    check_seed,
)
from rov_gym.simulation import Simulation
from rov_gym.state import SimState
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import MISMATCH_FIELDS, VehicleParams

#: Reset options the batched env accepts.
RESET_OPTIONS = ("reset_mask", "trajectory")
#: The largest number of sub-envs (and they must fit in memory: :func:`bytes_per_sub_env`).
MAX_NUM_ENVS = 1_000_000
#: Python objects and one step's info arrays per sub-env, beside the simulation's arrays
#: (measured: 12.5 KiB a sub-env in all at the defaults).
_OVERHEAD_BYTES = 6 * 1024


def bytes_per_sub_env(config: TaskConfig) -> int:
    """About how many bytes one sub-env of ``config`` holds in a batched env: the rows of
    :class:`rov_gym.simulation.Simulation` (state, delay queue, blocks of random draws,
    plant constants when randomized, its own reference when the dive is drawn), the
    observation and its copies, and the Python objects of its info."""
    from rov_gym import kernel

    floats = (
        kernel.N_SIM + 1 + kernel.N_GEN + kernel.N_OUT + len(MISMATCH_FIELDS)
        + max(1, config.delay_steps) * 4
        + kernel.BLOCK * config.n_normals
        + (kernel.BLOCK if config.faulty else 1) * kernel.N_UNIFORMS
        + 2 * config.n_obs  # float32 observation, its copy and the next one
        + (kernel.N_PLANT if config.randomize else 0)
        + (len(config.reference) if config.random_dive else 0)
    )  # fmt: skip
    return 8 * floats + _OVERHEAD_BYTES


def _masked(values: dict[str, Any], present: np.ndarray) -> dict[str, Any]:
    """``values`` (arrays over sub-envs) in ``SyncVectorEnv``'s layout, with ``_key`` masks
    (one fresh mask array, shared by the keys of this info)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        out[key] = value
        out["_" + key] = present
    return out


def _autoreset_mode(value: Any) -> AutoresetMode:
    """``value`` as an ``AutoresetMode`` (the mode, its value, or its name in snake case),
    or a one-line ``ParameterError`` listing them."""
    modes = {m.value.lower(): m for m in AutoresetMode}
    try:
        mode = AutoresetMode(value)
    except ValueError:
        mode = modes.get(str(value).replace("_", "").lower())
    if mode is None:
        raise ParameterError(
            f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
            f"(or 'next_step', 'same_step', 'disabled'), got {value!r}"
        )
    return mode


class PoseiBoTDepthVectorEnv(ConfigAttributes, gym.vector.VectorEnv):
    """N PoseiBoT depth-tracking tasks stepped together by the compiled kernel.

    Every sub-env is :class:`~rov_gym.env.PoseiBoTDepthEnv` with the same
    arguments (see its docstring for the task, the spaces, the reward, the info keys
    and all scenario options); only the random draws differ, one generator per sub-env.

    Parameters
    ----------
    num_envs:
        Number of sub-envs N, in [1, 1,000,000] and as many as fit in memory (refused
        with the estimate otherwise: :func:`bytes_per_sub_env`).
    autoreset_mode:
        ``"next_step"`` (default), ``"same_step"`` or ``"disabled"`` (an
        :class:`gymnasium.vector.AutoresetMode` is accepted too); see the module docstring.
    max_episode_steps:
        Optional step limit as ``gym.make(..., max_episode_steps=...)`` adds with
        ``TimeLimit`` (truncation after that many steps); ``None``: the env's own
        episode length alone. At most 1,000,000 (the longest episode).
    parallel:
        Step the sub-envs on numba's threads; ``None`` (default): from
        :data:`rov_gym.simulation.PARALLEL_MIN` sub-envs on. The numbers do not change.
    scenario:
        A scenario of :mod:`rov_gym.scenarios`; ``kwargs`` are merged over its arguments.
    frameskip:
        ``1`` only, as the single env (accepted for libraries that pass it).
    **kwargs:
        Every keyword argument of :class:`~rov_gym.env.PoseiBoTDepthEnv`
        (``render_mode`` included), validated as it validates them.

    Notes
    -----
    ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i``; a list seeds each sub-env;
    ``None`` continues each sub-env's generator. ``reset(options={"reset_mask": mask})``
    resets only the sub-envs where ``mask`` is True; ``options={"trajectory": ...}``
    dives the reset sub-envs along another LSPB for one episode. Actions are a
    ``(N, n_act)`` array; a wrong shape or a non-finite entry raises ``ValueError``,
    out-of-range entries are clipped to [-1, 1] (``info["action_clipped"]``).
    ``envs.sim_state`` is every sub-env's true state (:class:`~rov_gym.state.SimState`
    with a leading sub-env axis), ``envs.plant(i)`` sub-env ``i``'s plant.
    """

    metadata = {
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        parallel: bool | None = None,
        render_mode: str | None = None,
        scenario: str | None = None,
        frameskip: int = 1,
        **kwargs: Any,
    ) -> None:
        check_frameskip(frameskip)
        num_envs = check_int("num_envs", num_envs, low=1, high=MAX_NUM_ENVS)
        mode = _autoreset_mode(autoreset_mode)
        if max_episode_steps is not None:
            max_episode_steps = check_int(
                "max_episode_steps", max_episode_steps, low=1, high=MAX_STEPS
            )
        if parallel is not None and not isinstance(parallel, (bool, np.bool_)):
            raise ParameterError(f"parallel must be None, True or False, got {parallel!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        if scenario is not None:
            from rov_gym.scenarios import scenario_kwargs

            kwargs = scenario_kwargs(scenario, **kwargs)
        check_keys("PoseiBoT-Depth-v0", kwargs, ENV_KWARGS)
        self._kwargs = dict(kwargs)
        self.config = config = TaskConfig.from_kwargs(**kwargs)
        per_env = bytes_per_sub_env(config)
        check_memory("num_envs", num_envs, num_envs * per_env, per_env,
                     f"{num_envs} sub-envs of this task ({per_env / 1024:.3g} KiB each)")  # fmt: skip
        n = self.num_envs = int(num_envs)
        self.autoreset_mode = mode
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = render_mode
        self.metadata = {
            **self.metadata,
            "render_fps": max(1, round(1.0 / config.control_period)),
            "autoreset_mode": mode,
        }
        self._set_spaces(config, n)
        self._sim = Simulation(config, n, parallel=parallel)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._seeds: list[int | None] = [None] * n
        self._done = np.zeros(n, dtype=bool)
        self._needs_reset = True
        self._actions = np.zeros((n, config.n_act))
        self._renderers: dict[int, Any] = {}
        self._views: dict[int, _SubEnvView] = {}

    def _set_spaces(self, config: TaskConfig, n: int) -> None:
        """One sub-env's action and observation spaces (float32 boxes) and the batch's."""
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (config.n_act,), np.float32)
        self.single_observation_space = gym.spaces.Box(
            config.observation_low.astype(np.float32),
            config.observation_high.astype(np.float32),
            (config.n_obs,),
            np.float32,
        )
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)

    # ------------------------------------------------------ configuration, read-only
    @property
    def sim_state(self) -> SimState:
        """Every sub-env's true state (fields with a leading sub-env axis)."""
        return self._sim.sim_state()

    def plant(self, i: int) -> VehicleParams:
        """The simulated plant of sub-env ``i`` in its current episode (``env.plant``)."""
        return self._sim.plant(i)

    # ------------------------------------------------------------------ seeding
    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-envs' generators (created unseeded on first use, as ``gym.Env`` does)."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """The seed each sub-env's generator was made from (-1 if unknown)."""
        self.np_random  # noqa: B018  (makes the missing generators)
        return tuple(self._seeds)

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, self._seeds[i] = seeding.np_random()
            self._rngs[i] = rng
        return rng

    # --------------------------------------------------------------------- reset
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all sub-envs, or those of ``options["reset_mask"]``; see the class notes."""
        n = self.num_envs
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            first = check_seed("reset(seed=...)", seed, high=MAX_RESET_SEED - (n - 1))
            seeds = [first + i for i in range(n)]
        else:
            if isinstance(seed, (str, bytes, bool, np.bool_)) or not isinstance(seed, Sequence):
                raise ParameterError(
                    f"reset(seed=...) must be None, an int or a list of num_envs={n} seeds, "
                    f"got {seed!r}"
                )
            seeds = list(seed)
            if len(seeds) != n:
                raise ParameterError(
                    f"reset(seed=...) must be None, an int or a list of num_envs={n} seeds, "
                    f"got a list of length {len(seeds)}"
                )
            seeds = [check_seed(f"reset(seed=...)[{i}]", s) for i, s in enumerate(seeds)]
        options = {} if options is None else options
        check_keys("reset(options=...)", options, RESET_OPTIONS, error=ParameterError)
        mask = options.get("reset_mask")
        if mask is None:
            idx = np.arange(n)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ParameterError(
                    f"options['reset_mask'] must be a bool array of shape ({n},) with at least "
                    f"one True, got {mask!r}"
                )
            idx = np.flatnonzero(mask)
        trajectory = None
        if options.get("trajectory") is not None:
            trajectory = LSPB.from_mapping(options["trajectory"])
            self.config.check_dive(trajectory, "options['trajectory']")
        for i in idx.tolist():
            if seeds is not None and seeds[i] is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(seeds[i])
        self._sim.reset(idx, [self._rng(i) for i in idx.tolist()], trajectory)
        self._done[idx] = False
        self._needs_reset = False
        present = np.zeros(n, dtype=bool)
        present[idx] = True
        return self._sim.obs.copy(), self._info(present if mask is not None else None)

    # --------------------------------------------------------------------- step
    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env; see the class notes for actions and autoreset."""
        a, resetting, stepping = self._checked_step(actions)
        n, mode = self.num_envs, self.autoreset_mode
        rngs = self._rngs  # every one exists after the first reset
        sim = self._sim
        fresh = None
        if resetting is not None and resetting.any():
            # next-step autoreset: the finished sub-envs start over in the step's own pass
            # where the kernel can reset them alone (the common case), else below
            ridx = np.flatnonzero(resetting)
            if sim.fresh_resets_ok(ridx, [rngs[i] for i in ridx.tolist()]):  # type: ignore[misc]
                fresh = resetting
            sim.step(a, stepping, fresh)
        else:
            sim.step(a, None)
        reward = sim.reward.copy()
        terminated = sim.terminated
        truncated = sim.truncated
        if self.max_episode_steps is not None:
            truncated |= sim.k >= self.max_episode_steps  # as TimeLimit: terminated or not
        final = None
        if resetting is not None:  # next step: the finished ones start over, reward 0
            if resetting.any():
                if fresh is None:
                    sim.reset(ridx, [rngs[i] for i in ridx.tolist()])  # type: ignore[misc]
                reward[ridx] = 0.0
                terminated[ridx] = False
                truncated[ridx] = False
            self._done = terminated | truncated
            values = sim.info_rows()
        elif mode == AutoresetMode.SAME_STEP:
            values = sim.info_rows()
            done = terminated | truncated
            if done.any():
                final = self._same_step_reset(values, done)
        else:
            self._done = terminated | truncated
            values = sim.info_rows()
        info = _masked(values, np.ones(n, dtype=bool))
        if final is not None:
            final_obs, final_info, done = final
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"], info["_final_info"] = final_info, done.copy()
        return sim.obs.copy(), reward, terminated, truncated, info

    def _checked_step(self, actions: Any) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """The step's actions, checked into the ``(n, n_act)`` buffer, the sub-envs that
        start over in this step (next-step autoreset; else ``None``) and those stepped;
        raises for a step before reset, a finished sub-env with autoreset disabled and
        non-finite actions of a sub-env that is stepped."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        n, n_act = self.num_envs, self.config.n_act
        a = self._actions
        a[:] = check_actions("actions", actions, (n, n_act), self.config.action_mode)
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._done.any():
            raise RuntimeError(
                f"sub-envs {np.flatnonzero(self._done).tolist()} have finished; with "
                "autoreset_mode='disabled' reset them with reset(options={'reset_mask': mask}) "
                "before stepping them again"
            )
        resetting = self._done.copy() if mode == AutoresetMode.NEXT_STEP else None
        stepping = ~resetting if resetting is not None else np.ones(n, dtype=bool)
        finite = np.isfinite(a).all(axis=1)
        bad = np.flatnonzero(~finite & stepping)
        if len(bad):
            raise ValueError(
                f"actions must be finite, got {a[bad].tolist()} for sub-envs {bad.tolist()}"
            )
        return a, resetting, stepping

    def _same_step_reset(self, values: dict[str, Any], done: np.ndarray) -> tuple:
        """Same-step autoreset: the finished sub-envs' last observations and infos, kept as
        ``(final_obs, final_info, done)``, then those sub-envs reset and their entries of
        ``values`` replaced by their first info after the reset."""
        sim, rngs = self._sim, self._rngs
        didx = np.flatnonzero(done)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in didx.tolist():
            final_obs[i] = sim.obs[i].copy()
        final = final_obs, _masked(_only(values, didx), done), done
        sim.reset(didx, [rngs[i] for i in didx.tolist()])  # type: ignore[misc]
        _patch(values, sim.info_rows(didx), didx)  # their first info after the reset
        return final

    def _info(self, present: np.ndarray | None) -> dict[str, Any]:
        """Every sub-env's info in ``SyncVectorEnv``'s layout; ``present`` marks the sub-envs
        that have one (default: all); the entries of the others are zeros."""
        values = self._sim.info_rows()
        if present is None:
            return _masked(values, np.ones(self.num_envs, dtype=bool))
        return _masked(_only(values, np.flatnonzero(present)), present)

    # ------------------------------------------------------------------ extras
    def render(self) -> tuple[Any, ...] | None:
        """A frame of every sub-env (``render_mode="rgb_array"``), drawn as the single env draws."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human' "
                'to gym.make_vec("PoseiBoT-Depth-v0", render_mode=...)'
            )
            return None
        from rov_gym.render import Renderer  # optional dependency

        frames = []
        for i in range(self.num_envs):
            r = self._renderers.get(i)
            if r is None:
                r = self._renderers[i] = Renderer(self._view(i))
            frames.append(r.render("rgb_array"))
        return tuple(frames)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Gymnasium's ``VectorEnv.call``: ``name`` on each sub-env, as a tuple.

        ``"render"`` draws each sub-env; a method is called once per sub-env with the
        arguments given; any other attribute is each sub-env's own value, as
        :meth:`get_attr` gives it.
        """
        if name == "render":
            frames = self.render()
            return (None,) * self.num_envs if frames is None else frames
        values = self.get_attr(name)
        if callable(values[0]):
            return tuple(value(*args, **kwargs) for value in values)
        return values

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Gymnasium's ``VectorEnv.get_attr``: the attribute of each sub-env, as a tuple.

        What differs between sub-envs is each one's own, as the single env would give it:
        ``plant``, ``trajectory``, ``reference``, ``sim_state``, ``np_random``,
        ``np_random_seed``, and ``action_space``/``observation_space`` (the single spaces).
        The rest is the shared configuration, once per sub-env.
        """
        return tuple(getattr(self._view(i), name) for i in range(self.num_envs))

    def _view(self, i: int) -> _SubEnvView:
        view = self._views.get(i)
        if view is None:
            view = self._views[i] = _SubEnvView(self, i)
        return view

    def set_attr(self, name: str, values: Any) -> None:
        """Gymnasium's ``VectorEnv.set_attr``; the sub-envs share one configuration, so only
        attributes that are not part of it can be set (as on ``SyncVectorEnv``'s envs)."""
        if hasattr(self.config, name) or name in ("num_envs", "autoreset_mode"):
            raise AttributeError(
                f"cannot set {name!r}: the sub-envs of a batched env share one configuration; "
                "build a new env with the keyword argument instead"
            )
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr needs {self.num_envs} values, got {len(values)}")
        if any(v is not values[0] and v != values[0] for v in values):
            raise ValueError(
                f"set_attr({name!r}) on a batched env needs one value for all sub-envs"
            )
        setattr(self, name, values[0])

    def close_extras(self, **kwargs: Any) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


def _only(values: dict[str, Any], idx: np.ndarray) -> dict[str, Any]:
    """New arrays with the entries ``idx`` of ``values`` and zeros elsewhere."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        v = np.zeros_like(value)
        v[idx] = value[idx]
        out[key] = v
    return out


def _patch(values: dict[str, Any], rows: dict[str, Any], idx: np.ndarray) -> None:
    """Write the infos ``rows`` of the sub-envs ``idx`` into ``values``, in place."""
    for key, value in rows.items():
        values[key][idx] = value


class _SubEnvView:
    """One sub-env of a batched env as the single env shows it: its own plant, dive,
    reference, state, generator and spaces; everything else is the batched env's
    (:meth:`PoseiBoTDepthVectorEnv.get_attr`, the renderer)."""

    def __init__(self, venv: PoseiBoTDepthVectorEnv, i: int) -> None:
        self._venv, self._i = venv, i
        self.config = venv.config
        self.metadata = venv.metadata
        self.unwrapped = self

    @property
    def sim_state(self) -> SimState:
        return self._venv._sim.sim_state(self._i)

    @property
    def reference(self) -> np.ndarray:
        sim = self._venv._sim
        return sim.ref[self._i if sim.ref.shape[0] > 1 else 0]

    @property
    def trajectory(self) -> LSPB:
        return self._venv._sim.trajectories[self._i]

    @property
    def plant(self) -> VehicleParams:
        return self._venv.plant(self._i)

    @property
    def np_random(self) -> np.random.Generator:
        return self._venv._rng(self._i)

    @property
    def np_random_seed(self) -> int | None:
        return self._venv.np_random_seed[self._i]

    @property
    def action_space(self) -> gym.Space:
        return self._venv.single_action_space

    @property
    def observation_space(self) -> gym.Space:
        return self._venv.single_observation_space

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._venv, name)
