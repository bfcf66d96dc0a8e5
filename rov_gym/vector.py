"""PoseiBoT-Depth-v0 for N vehicles at once: a native batched ``gymnasium.vector.VectorEnv``.

``gym.make_vec("PoseiBoT-Depth-v0", num_envs=N)`` (the default vectorization
mode for this id, or ``vectorization_mode="vector_entry_point"``) returns a
:class:`PoseiBoTDepthVectorEnv`. It steps all N vehicles with numpy over the
batch: the model of :mod:`rov_gym.simulator` (eqs. 1-5, RK4 with the exact
thruster lag), the pressure sensors of :mod:`rov_gym.sensors`, the reward and
the observation of :class:`~rov_gym.env.PoseiBoTDepthEnv`, each written as
operations on ``(rows, N)`` arrays.

Equivalence with the single env
-------------------------------
Sub-env ``i`` of a batch reset with ``seed=s`` is the single env reset with
``seed=s + i`` (the convention of ``SyncVectorEnv``): the same observations,
rewards, flags and info values, bit for bit (up to the sign of an exact zero, where
a term that is exactly zero is left out). Three things make that hold:

- every sub-env owns its ``np.random.Generator`` and consumes it exactly as the
  single env consumes ``np_random`` (reset draws, domain randomization, the
  Gauss-Markov current, then a block of standard normals, and of uniforms for
  faulty sensors, every ``_BLOCK`` observations);
- every batched expression keeps the single env's order of floating-point
  operations per element (grouping rows into one numpy call only where the
  association is the same; ``x - y`` is written ``x + (-y)`` only where IEEE
  arithmetic makes the two identical);
- numpy's float64 ``sin``, ``cos``, ``floor`` and ``%`` give the results of
  Python's ``math`` and float operators.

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
``info["_" + key]`` says which sub-envs have the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from rov_gym.env import _BLOCK, ACTION_MODES, PoseiBoTDepthEnv
from rov_gym.errors import ParameterError, check_range
from rov_gym.vehicle import MISMATCH_FIELDS, VehicleParams, perturb

_DEG = 180.0 / math.pi
_TWO_PI = 2.0 * math.pi
_FACTOR_KEYS = tuple(MISMATCH_FIELDS)  # order of info["plant_factors"]
BACKENDS = ("auto", "numpy", "scalar")
#: Below this many sub-envs, ``backend="auto"`` steps them one by one in Python floats:
#: a numpy call on a tiny array costs more than the scalar arithmetic it replaces.
SCALAR_BELOW = 16


class _PlantConstants:
    """Model constants of :func:`rov_gym.simulator.make_derivative` for M plants at once.

    Built from factor arrays of length M with the arithmetic ``perturb``,
    ``make_derivative`` and ``_make_thrust_map`` apply to one plant, so that each
    constant is the same number. Attributes are (M,) arrays; :meth:`scalars` turns a
    table of one plant into Python floats (the fast operand for numpy rows).
    """

    NAMES = (
        ("xa", "ya", "za", "zy", "xz", "yx", "im1", "im2", "im3", "wmb", "xbb", "ybb", "zbb")
        + tuple(f"j{i}{k}" for i in (1, 2, 3) for k in (1, 2, 3))
        + tuple(f"r{i}{k}" for i in (1, 2, 3) for k in (1, 2, 3))
        + tuple(f"dl{i}" for i in range(1, 7))
        + tuple(f"dq{i}" for i in range(1, 7))
        + ("gain",)
    )

    def __init__(self, vehicle: VehicleParams, factors: Mapping[str, np.ndarray], m: int) -> None:
        one = np.ones(m)
        f = {k: np.asarray(factors.get(k, one), dtype=float) * one for k in _FACTOR_KEYS}
        self.mass = mass = float(vehicle.mass)
        neg = -(np.asarray(vehicle.added_mass)[:, None] * f["added_mass"])  # -(v * factor)
        self.xa, self.ya, self.za = neg[0], neg[1], neg[2]
        diag = np.zeros((m, 3, 3))
        for i in range(3):
            diag[:, i, i] = neg[3 + i]
        j_arr = np.asarray(vehicle.inertia)[None] + diag  # inertia + diag([ka, ma, na])
        inv = np.linalg.inv(j_arr)
        for i in range(3):
            for k in range(3):
                setattr(self, f"j{i + 1}{k + 1}", j_arr[:, i, k].copy())
                setattr(self, f"r{i + 1}{k + 1}", inv[:, i, k].copy())
        self.im1, self.im2, self.im3 = (1.0 / (mass + x) for x in (self.xa, self.ya, self.za))
        for i in range(6):
            setattr(self, f"dl{i + 1}", vehicle.linear_damping[i] * f["damping"])
            setattr(self, f"dq{i + 1}", vehicle.quadratic_damping[i] * f["damping"])
        bu = vehicle.buoyancy * f["buoyancy"]
        self.wmb = vehicle.weight - bu
        cob = [c * f["center_of_buoyancy"] for c in vehicle.center_of_buoyancy]
        self.xbb, self.ybb, self.zbb = cob[0] * bu, cob[1] * bu, cob[2] * bu
        self.zy, self.xz, self.yx = self.za - self.ya, self.xa - self.za, self.ya - self.xa
        self.gain = vehicle.thrust_gain * f["thrust_gain"]
        for g in self.gain.tolist():
            check_range("thrust_gain", g, low=0.0, low_inclusive=False, high=10.0)
        lm = np.asarray(vehicle.thrust_map)
        self.lmap = [[lm[i, k] * self.gain for k in range(4)] for i in range(6)]
        # restoring-moment terms to keep (a zero coordinate makes them exact zeros)
        self.has_xbb, self.has_ybb, self.has_zbb = (
            bool(np.any(v != 0.0)) for v in (self.xbb, self.ybb, self.zbb)
        )

    def scalars(self) -> _PlantConstants:
        """This table of one plant with every constant a Python float."""
        for name in self.NAMES:
            setattr(self, name, float(getattr(self, name)[0]))
        self.lmap = [[float(v[0]) for v in row] for row in self.lmap]
        return self

    def assign(self, other: _PlantConstants, idx: np.ndarray) -> None:
        """Put the plants of ``other`` in the entries ``idx`` of this (N,) table."""
        for name in self.NAMES:
            getattr(self, name)[idx] = getattr(other, name)
        for row, orow in zip(self.lmap, other.lmap, strict=True):
            for v, ov in zip(row, orow, strict=True):
                v[idx] = ov
        self.stack(len(self.xa))

    #: the stacked (rows, N) constants of the batched derivative, from the entries named
    STACKS = {
        "st_xa": ("xa", "ya", "za"),
        "st_zxy": ("zy", "xz", "yx"),
        "st_im": ("im1", "im2", "im3"),
        "st_j1": ("j11", "j21", "j31"),  # columns of I + M_A (rows of the product)
        "st_j2": ("j12", "j22", "j32"),
        "st_j3": ("j13", "j23", "j33"),
        "st_r1": ("r11", "r21", "r31"),  # columns of its inverse
        "st_r2": ("r12", "r22", "r32"),
        "st_r3": ("r13", "r23", "r33"),
        "st_dl": tuple(f"dl{i}" for i in range(1, 7)),
        "st_dq": tuple(f"dq{i}" for i in range(1, 7)),
    }

    def stack(self, n: int) -> _PlantConstants:
        """Build the :attr:`STACKS` as full (rows, ``n``) arrays: an operand of the
        same shape keeps numpy on its contiguous path (a (rows, 1) column does not)."""
        for name, parts in self.STACKS.items():
            block = np.empty((len(parts), n))
            for i, part in enumerate(parts):
                block[i] = getattr(self, part)
            setattr(self, name, block)
        return self


class PoseiBoTDepthVectorEnv(gym.vector.VectorEnv):
    """N PoseiBoT depth-tracking tasks stepped together with numpy.

    Every sub-env is :class:`~rov_gym.env.PoseiBoTDepthEnv` with the same
    arguments (see its docstring for the task, the spaces, the reward and all
    scenario options); only the random draws differ, one generator per sub-env.

    Parameters
    ----------
    num_envs:
        Number of sub-envs N (>= 1).
    autoreset_mode:
        ``"next_step"`` (default), ``"same_step"`` or ``"disabled"`` (an
        :class:`gymnasium.vector.AutoresetMode` is accepted too); see the module docstring.
    max_episode_steps:
        Optional step limit as ``gym.make(..., max_episode_steps=...)`` adds with
        ``TimeLimit`` (truncation after that many steps); ``None``: the env's own
        ``episode_duration`` alone.
    backend:
        ``"numpy"``: all sub-envs as numpy rows over the batch; ``"scalar"``: one after
        another in Python floats (the single env's own code); ``"auto"`` (default):
        ``"scalar"`` below :data:`SCALAR_BELOW` sub-envs, where numpy's per-call cost
        outweighs the arithmetic, else ``"numpy"``. Both give the same numbers.
    **kwargs:
        Every keyword argument of :class:`~rov_gym.env.PoseiBoTDepthEnv`
        (``render_mode`` included), validated by it.

    Notes
    -----
    ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i``; a list seeds each
    sub-env; ``None`` continues each sub-env's generator. ``reset(options={"reset_mask":
    mask})`` resets only the sub-envs where ``mask`` is True. Actions are a
    ``(N, n_act)`` array; a wrong shape or a non-finite entry raises ``ValueError``,
    out-of-range entries are clipped to [-1, 1] (``info["action_clipped"]``).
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
        backend: str = "auto",
        **kwargs: Any,
    ) -> None:
        if (
            not isinstance(num_envs, (int, np.integer))
            or isinstance(num_envs, bool)
            or num_envs < 1
        ):
            raise ParameterError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        modes = {m.value.lower(): m for m in AutoresetMode}
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            mode = modes.get(str(autoreset_mode).replace("_", "").lower())
        if mode is None:
            raise ParameterError(
                f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                f"(or 'next_step', 'same_step', 'disabled'), got {autoreset_mode!r}"
            )
        if max_episode_steps is not None and (
            not isinstance(max_episode_steps, (int, np.integer))
            or isinstance(max_episode_steps, bool)
            or max_episode_steps < 1
        ):
            raise ParameterError(
                f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}"
            )
        if backend not in BACKENDS:
            raise ParameterError(f"backend must be one of {BACKENDS}, got {backend!r}")
        # The single env validates every argument and is the template of each sub-env.
        self._kwargs = dict(kwargs)
        self._template = env = PoseiBoTDepthEnv(**kwargs)
        n = self.num_envs = int(num_envs)
        if backend == "auto":
            backend = "scalar" if n < SCALAR_BELOW else "numpy"
        self.backend = backend
        self._envs = (
            [env] + [PoseiBoTDepthEnv(**kwargs) for _ in range(n - 1)]
            if backend == "scalar"
            else None
        )
        self._mirrors: dict[int, PoseiBoTDepthEnv] = {}
        self.autoreset_mode = mode
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.metadata = {**env.metadata, "autoreset_mode": mode}
        self.render_mode = env.render_mode
        for name in (
            "vehicle",
            "sensor",
            "trajectory",
            "control_period",
            "substeps",
            "action_mode",
            "preview_steps",
            "depth_weight",
            "pitch_weight",
            "thrust_weight",
            "initial_depth_spread",
            "initial_angle_spread",
            "pool_depth",
            "episode_duration",
            "current",
            "mismatch",
            "randomize",
            "actuation_delay",
            "n_steps",
            "reference",
        ):
            setattr(self, name, getattr(env, name))
        self.single_action_space = env.action_space
        self.single_observation_space = env.observation_space
        self.action_space = batch_space(env.action_space, n)
        self.observation_space = batch_space(env.observation_space, n)

        self._active = ACTION_MODES[self.action_mode]
        n_act = self._n_act = len(self._active)
        p1 = self.preview_steps + 1
        self._n_obs = n_obs = env.observation_space.shape[0]
        low, high = env.observation_space.low, env.observation_space.high
        # saturation of the instruments (rows of the reading block, the space's bounds:
        # -1, 6, +-5 and +-10 are exact in the space's float32)
        self._saturation = [
            (slice(0, 1), float(low[0]), float(high[0])),
            (slice(4, 7), float(low[4]), float(high[4])),
            (slice(7, 10), float(low[7]), float(high[7])),
        ]
        # reference windows: row k is what the observation shows at step k
        windows = np.lib.stride_tricks.sliding_window_view(self.reference, p1)
        self._ref_windows32 = windows.astype(np.float32)
        # the single env's own step constants (one definition for both)
        self._thrust_limit = env._thrust_limit
        self._termination_penalty = env._termination_penalty
        self._nonfinite_cost = env._nonfinite_cost
        self._delay_steps = env._delay_steps

        # integrator constants (simulator.Integrator)
        self._h = self.control_period / self.substeps
        tc = self.vehicle.thruster_time_constant
        times = [
            (i * self._h, (i + 0.5) * self._h, (i + 1) * self._h) for i in range(self.substeps)
        ]
        self._decay = [
            tuple(math.exp(-t / tc) if tc > 0.0 else 0.0 for t in stage) for stage in times
        ]
        self._decay_end = math.exp(-self.control_period / tc) if tc > 0.0 else 0.0

        # plant: shared (mismatch only) or one per sub-env (randomize)
        self._factors = np.ones((len(_FACTOR_KEYS), n))
        for j, key in enumerate(_FACTOR_KEYS):
            self._factors[j] = self.mismatch.get(key, 1.0)
        self._rand_keys = sorted(self.randomize)
        m = n if self._rand_keys else 1
        base = {k: np.full(m, v) for k, v in self.mismatch.items()}
        self._pc = _PlantConstants(self.vehicle, base, m)
        if not self._rand_keys:
            self._pc.scalars()
        self._pc.stack(n)
        self._unit_gain = not self._rand_keys and self._pc.gain == 1.0  # gain * T is T
        lmap = np.asarray(self.vehicle.thrust_map)
        self._force_terms = [[k for k in self._active if lmap[i, k] != 0.0] for i in range(6)]

        # current
        self._has_current = self.current is not None
        cm = self.current or {}
        self._gm_std = cm.get("gauss_markov_std", 0.0)
        self._gm_decay = (
            math.exp(-self.control_period / cm["gauss_markov_time"]) if self._gm_std > 0.0 else 0.0
        )
        self._gm_drive = self._gm_std * math.sqrt(1.0 - self._gm_decay**2)
        self._cur_velocity = np.array(cm.get("velocity", (0.0, 0.0, 0.0)))[:, None]
        self._gm = np.zeros((3, n))
        self._cur = np.zeros((3, n))

        # sensors
        s = self.sensor
        self._faulty = s.dropout_rate > 0.0 or s.corrupt_rate > 0.0
        self._n_normals = 13 + (3 if self._gm_std > 0.0 else 0)
        self._pitch_bias = np.array([0.0, s.pitch_bias, 0.0])[:, None]

        # per-sub-env state, (rows, N) layout
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._seeds: list[int | None] = [None] * n
        self._state = np.zeros((12, n))
        self._thrust = np.zeros((4, n))
        self._k = np.zeros(n, dtype=np.int64)
        self._last_action = np.zeros((n_act, n))
        self._last_readings = np.zeros((4, n))
        self._queue = np.zeros((self._delay_steps, 4, n))
        self._queue_at = 0
        # random draws as rings (slot, sub-env, draw): a step's draws of all sub-envs are
        # in one slot (``_observe``); a refill draws its blocks into ``_draw_*`` first
        # (numpy draws into contiguous arrays only)
        self._normals = np.zeros((_BLOCK, n, self._n_normals))
        self._uniforms = np.zeros((_BLOCK, n, 8)) if self._faulty else None
        self._draw_n = np.zeros((n, _BLOCK, self._n_normals))  # a refill's blocks, as drawn
        self._draw_u = np.zeros((n, _BLOCK, 8)) if self._faulty else None
        self._noise = np.zeros((self._n_normals, n))  # this step's normals, (draw, sub-env)
        self._slot = 0
        self._obs = np.zeros((n, n_obs), dtype=np.float32)
        self._done = np.zeros(n, dtype=bool)
        self._all = np.arange(n)
        self._trig = np.zeros((2, 3, n))  # cos, sin of phi, theta, psi
        self._trig_obs = np.zeros((2, 3, n))  # the same, of the state last observed
        self._trig_valid = False
        # each sensor's |x|, |y|, |z| and signs: products shared between sensors
        self._sensor_plan = [
            tuple((abs(v), v < 0.0) for v in pos) for pos in self.sensor.depth_positions
        ]
        self._k_buffers = [np.zeros((12, n)) for _ in range(4)]  # RK4 stages, stage state
        # generalized forces: only rows lo:hi may be non-zero; tau_c = L T_cmd and
        # dtau = L (T_0 - T_cmd) of those rows, and tau_c + e dtau at the three stage
        # times as (2, 3, N) (X Y Z, K M N), the other rows exact zeros
        used = [i for i, cols in enumerate(self._force_terms) if cols] or [0]
        lo, hi = self._tau_rows = (min(used), max(used) + 1)
        self._tau_c, self._tau_d = np.zeros((hi - lo, n)), np.zeros((hi - lo, n))
        self._tau_stage = [np.zeros((2, 3, n)) for _ in range(3)]
        self._update_force_columns()
        # work arrays of the derivative
        # (one 6-row scratch serves the rotation's, the Euler rates' and the damping's
        # temporaries in turn: a small working set stays in cache)
        shapes = {"s6": (6, n), "t3": (3, n), "rm": (3, 3, n), "v6": (6, n),
                  "kk": (2, 5, n), "ww": (5, n), "vv": (5, n), "cc": (2, 3, n)}  # fmt: skip
        self._work = {k: np.zeros(shape) for k, shape in shapes.items()}
        self._obs64 = np.zeros((10, n))  # instrument readings before the float32 cast
        self._obs_std = np.repeat(  # noise std of observation rows 1-9 (attitude, nu_1, nu_2)
            [[s.attitude_noise_std]] * 3 + [[s.velocity_noise_std]] * 3 + [[s.rate_noise_std]] * 3,
            n,
            axis=1,
        )
        self._needs_reset = True

    # ------------------------------------------------------------------ seeding
    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-envs' generators (created unseeded on first use, as ``gym.Env`` does)."""
        if self._envs is not None:
            return tuple(env.np_random for env in self._envs)
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """The seed each sub-env's generator was made from (-1 if unknown)."""
        if self._envs is not None:
            return tuple(env.np_random_seed for env in self._envs)
        self.np_random  # noqa: B018  (makes the missing generators)
        return tuple(self._seeds)

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, self._seeds[i] = seeding.np_random()
            self._rngs[i] = rng
        return rng

    # ------------------------------------------------------------------ physics
    def _derivative(
        self,
        s: np.ndarray,
        tau: np.ndarray,
        cur: np.ndarray | None,
        out: np.ndarray,
        trig: np.ndarray | None = None,
    ) -> np.ndarray:
        """d/dt of the (12, N) state ``s`` under the forces ``tau`` ((2, 3, N): X Y Z, K M N), into ``out``.

        Eqs. (1) and (3) as :func:`rov_gym.simulator.make_derivative` writes them, with
        the same order of operations per element, grouped into as few numpy calls as
        that order allows: the rotation matrix as one (3, 3, N) array, the translational
        and rotational rows of Coriolis, damping and restoring terms as stacked blocks
        (cyclic shifts of the velocities and momenta are slices of (5, N) copies).
        """
        c, b = self._pc, self._work
        if trig is None:  # else cos and sin of s[3:6], already computed
            trig = self._trig
            np.cos(s[3:6], out=trig[0])
            np.sin(s[3:6], out=trig[1])
        mul, add, sub = np.multiply, np.add, np.subtract
        cf, ct = trig[0, 0], trig[0, 1]
        sf, st, sp = trig[1, 0], trig[1, 1], trig[1, 2]
        sc = trig[::-1, 0]  # [sin phi, cos phi]
        s6, t3 = b["s6"], b["t3"]
        # eq. (1): the rotation R_zyx, rm[i, j] = a_(i+1)(j+1); [cos psi, sin psi] = trig[:, 2]
        cs, rm = trig[:, 2], b["rm"]
        ap, q2, t2 = s6[0:2], s6[2:4], s6[4:6]
        np.negative(sp, out=ap[0])
        ap[1] = trig[0, 2]  # ap = [-sin psi, cos psi]
        mul(sc, st, out=q2)  # [st sf, st cf]
        mul(cs, ct, out=rm[0:2, 0])  # a11, a21
        mul(cs, q2[0], out=rm[0:2, 1])
        mul(ap, cf, out=t2)
        rm[0:2, 1] += t2  # a12 = cp st sf - sp cf, a22 = sp st sf + cp cf
        mul(cs, q2[1], out=rm[0:2, 2])
        mul(ap, sf, out=t2)
        rm[0:2, 2] -= t2  # a13 = cp st cf + sp sf, a23 = sp st cf - cp sf
        np.negative(st, out=rm[2, 0])
        mul(sc, ct, out=rm[2, 1:3])  # a32 = ct sf, a33 = ct cf
        nu1, nu2 = s[6:9], s[9:12]
        u, v, w, p, q, r = s[6], s[7], s[8], s[9], s[10], s[11]
        o = out[0:3]
        mul(rm[:, 0], u, out=o)
        mul(rm[:, 1], v, out=t3)
        o += t3
        mul(rm[:, 2], w, out=t3)
        o += t3
        # Euler-angle rates, J_2 = T(Theta)
        x2, y2 = s6[0:2], s6[2:4]
        mul(sc, q, out=x2)  # [q sf, q cf]
        mul(trig[:, 0], r, out=y2)  # [r cf, r sf]
        qs, ict, t = t3  # (t3 is free until the momenta)
        add(x2[0], y2[0], out=qs)
        sub(x2[1], y2[1], out=out[4])
        np.divide(1.0, ct, out=ict)
        mul(qs, st, out=t)
        t *= ict
        add(p, t, out=out[3])
        mul(qs, ict, out=out[5])
        # relative velocity nu_r = nu - R^T v_c, and [u_r v_r w_r p q r]
        if cur is None:
            v6 = s[6:12]
        else:
            v6 = b["v6"]
            mul(rm[0], cur[0], out=t3)
            t3 += rm[1] * cur[1]
            t3 += rm[2] * cur[2]
            sub(nu1, t3, out=v6[0:3])
            v6[3:6] = nu2
        nu1r = v6[0:3]
        # momenta k = M_RB nu_1 + M_A nu_1r and h = (I + M_A) nu_2, and their cyclic shifts
        kk, ww, vv, cc = b["kk"], b["ww"], b["vv"], b["cc"]
        mul(nu1, c.mass, out=kk[0, 0:3])
        mul(c.st_xa, nu1r, out=t3)
        kk[0, 0:3] += t3
        h = kk[1, 0:3]
        mul(c.st_j1, p, out=h)
        mul(c.st_j2, q, out=t3)
        h += t3
        mul(c.st_j3, r, out=t3)
        h += t3
        kk[:, 3:5] = kk[:, 0:2]
        ww[0:3] = nu2
        ww[3:5] = nu2[0:2]
        # eq. (3): tau - (C_RB + C_A) nu, rows X Y Z (cc[0]) and K M N (cc[1])
        mul(ww[1:4], kk[:, 2:5], out=cc)
        sub(tau, cc, out=cc)
        t6 = s6.reshape(2, 3, -1)
        mul(ww[2:5], kk[:, 1:4], out=t6)
        cc += t6
        vv[0:3] = nu1r
        vv[3:5] = nu1r[0:2]
        mul(c.st_zxy, vv[1:4], out=t3)
        t3 *= vv[2:5]
        cc[1] -= t3
        # - D(nu_r) nu_r for the six rows at once
        d6 = s6
        np.abs(v6, out=d6)
        d6 *= c.st_dq
        d6 += c.st_dl
        d6 *= v6
        cc.reshape(6, -1)[...] -= d6
        # - g(eta): (W - B) on the forces, the centre of buoyancy on the moments
        mul(rm[2], c.wmb, out=t3)
        cc[0] += t3
        f4, f5, f6 = cc[1, 0], cc[1, 1], cc[1, 2]
        a32, a33 = rm[2, 1], rm[2, 2]
        xbb, ybb, zbb = c.xbb, c.ybb, c.zbb
        if c.has_ybb:
            f4 -= ybb * a33
        if c.has_zbb:
            f4 += zbb * a32
            f5 += zbb * st
        if c.has_xbb:
            f5 += xbb * a33
            f6 -= xbb * a32
        if c.has_ybb:
            f6 -= ybb * st
        mul(cc[0], c.st_im, out=out[6:9])
        o = out[9:12]
        mul(c.st_r1, f4, out=o)
        mul(c.st_r2, f5, out=t3)
        o += t3
        mul(c.st_r3, f6, out=t3)
        o += t3
        return out

    def _force(self, thrust: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Rows ``lo:hi`` of tau = g L T for (4, N) thrusts, into the (hi - lo, N) ``out``.

        One column of L per active thruster, summed in thruster order as
        ``_make_thrust_map`` sums a row's non-zero entries: a zero entry or an unused
        thruster (exactly 0 N) adds an exact zero, so the sums are the same numbers.
        The rows outside ``lo:hi`` have no term at all.
        """
        (j0, c0), *rest = self._force_cols
        np.multiply(c0, thrust[j0], out=out)
        tmp = self._work["s6"][: len(out)]  # (the derivative's scratch, free here)
        for j, c in rest:
            np.multiply(c, thrust[j], out=tmp)
            out += tmp
        return out

    def _update_force_columns(self) -> None:
        """The columns of g L of the active thrusters, rows ``lo:hi``, as (rows, N) arrays."""
        lo, hi = self._tau_rows
        lm = self._pc.lmap
        self._force_cols = []
        for j in self._active:
            block = np.empty((hi - lo, self.num_envs))
            for row in range(lo, hi):
                block[row - lo] = lm[row][j]
            self._force_cols.append((j, block))

    def _integrate(self, s: np.ndarray, thrust0: np.ndarray, command: np.ndarray) -> np.ndarray:
        """One control period of RK4 with the exact thruster lag (``Integrator.step``)."""
        f = self._derivative
        cur = self._cur if self._has_current else None
        h = self._h
        hh = 0.5 * h
        h6 = h / 6.0
        ka, kb, kc, stage = self._k_buffers
        taus = self._tau_stage
        tc = self._force(command, self._tau_c)
        dt = self._force(thrust0 - command, self._tau_d)
        lo, hi = self._tau_rows
        trig = self._trig_obs if self._trig_valid else None  # of s, from the last observation
        self._trig_valid = False
        for e0, e1, e2 in self._decay:
            # tau_c + e dtau at the stage's time (rows outside lo:hi stay exact zeros)
            for buf, e in zip(taus, (e0, e1, e2), strict=True):
                row = buf.reshape(6, -1)[lo:hi]
                np.multiply(dt, e, out=row)
                row += tc
            tau0, tau1, tau2 = taus
            # k1 -> ka, k2 -> kb, k3 -> kc, then k4 -> ka once k1 is summed: four buffers
            f(s, tau0, cur, ka, trig)
            trig = None
            # stage states: the derivative reads rows 3-11 only (attitude and velocities)
            np.multiply(ka[3:], hh, out=stage[3:])
            stage[3:] += s[3:]
            f(stage, tau1, cur, kb)
            np.multiply(kb[3:], hh, out=stage[3:])
            stage[3:] += s[3:]
            f(stage, tau1, cur, kc)
            np.multiply(kc[3:], h, out=stage[3:])
            stage[3:] += s[3:]
            kb += kc  # k1 + 2 (k2 + k3) + k4, in the single env's order
            kb *= 2.0
            kb += ka
            f(stage, tau2, cur, ka)
            kb += ka
            kb *= h6
            s = s + kb
        return s

    # ------------------------------------------------------------------ sensors
    def _refill(self, idx: np.ndarray, base: int) -> None:
        """Draw the next block of random numbers for the sub-envs ``idx`` (``env._draws``).

        Row ``j`` of a sub-env's block goes to slot ``(base + j) % _BLOCK`` of the rings,
        so that every sub-env's draws of one step lie in one slot (see ``_observe``).
        """
        m = len(idx)
        if m == 0:
            return
        split = _BLOCK - base
        # one generator per sub-env, drawn in the single env's order (normals, uniforms)
        normals = self._draw_n[:m]
        uniforms = None if self._uniforms is None else self._draw_u[:m]
        rngs = self._rngs
        for col, i in enumerate(idx.tolist()):
            rng = rngs[i] or self._rng(i)
            rng.standard_normal(out=normals[col])
            if uniforms is not None:
                rng.random(out=uniforms[col])
        if m == self.num_envs:  # every sub-env: whole slots, no index array
            idx = slice(None)
        for ring, block in ((self._normals, normals), (self._uniforms, uniforms)):
            if ring is None:
                continue
            # a step's draws as one opaque item (np.void): the copy moves whole records
            # instead of looping over their few floats
            item = np.dtype((np.void, block.shape[2] * block.itemsize))
            ring, block = ring.view(item)[..., 0], block.view(item)[..., 0]
            ring[base:, idx] = block[:, :split].swapaxes(0, 1)
            if base:
                ring[:base, idx] = block[:, split:].swapaxes(0, 1)

    def _observe(self, idx: np.ndarray | slice) -> None:
        """Observations of the sub-envs ``idx`` into ``self._obs`` (``env._observe``).

        ``slice(None)`` is the step's pass over every sub-env: each one takes the next
        row of its block of draws, which for all of them lies in slot ``self._slot`` of
        the rings (a sub-env starting a block writes it from that slot on), so the
        step's draws are one contiguous ``(N, draws)`` block. An index array observes
        sub-envs just reset (the first row of a fresh block), written from the slot the
        last pass read, so that their next row is in the next pass's slot.
        """
        s = self.sensor
        k = self._k[idx]
        rows = self._all[idx]
        full = isinstance(idx, slice)
        slot = self._slot if full else (self._slot - 1) % _BLOCK
        fresh = (k & (_BLOCK - 1)) == 0  # k % _BLOCK == 0 (_BLOCK is a power of two)
        if full:
            if fresh.any():
                self._refill(rows[fresh], slot)
            noise = self._noise
            np.copyto(noise, self._normals[slot].T)
            self._slot = (slot + 1) % _BLOCK
        else:
            if not fresh.all():  # pragma: no cover - only reset sub-envs are observed alone
                raise RuntimeError("only sub-envs just reset can be observed outside a step")
            self._refill(rows, slot)
            noise = np.ascontiguousarray(self._normals[slot, rows].T)
        if self._gm_std > 0.0:
            g = self._gm_decay * self._gm[:, idx]
            g += self._gm_drive * noise[13:16]
            self._gm[:, idx] = g
            self._cur[:, idx] = self._cur_velocity + g
        state = self._state[:, idx]
        m = state.shape[1]
        z = state[2]
        # cos and sin of the attitude, kept for the next step's first RK4 stage
        if isinstance(idx, slice):
            trig = self._trig_obs
            np.cos(state[3:6], out=trig[0])
            np.sin(state[3:6], out=trig[1])
            self._trig_valid = True
        else:
            trig = np.empty((2, 3, m))
            np.cos(state[3:6], out=trig[0])
            np.sin(state[3:6], out=trig[1])
            self._trig_obs[:, :, idx] = trig
        cf, ct, sf, st = trig[0, 0], trig[0, 1], trig[1, 0], trig[1, 1]
        # sensors.DepthSensorArray.read: four readings, faults, median-of-four fusion
        coefficients = (-st, ct * sf, ct * cf)  # a, b, c
        sd, bias = s.depth_noise_std, s.depth_bias
        d = np.empty((4, m))
        products: dict = {}
        for i, sensor in enumerate(self._sensor_plan):
            t = z
            for axis, (size, negative) in enumerate(sensor):
                # a * x for x = -|x| is -(a |x|) exactly: one product per distinct |x|
                p = products.get((axis, size))
                if p is None:
                    p = products[axis, size] = coefficients[axis] * size
                if axis == 0:
                    t = z - p if negative else z + p
                elif negative:
                    t -= p
                else:
                    t += p
            if bias:
                t += bias
            np.add(t, sd * noise[i], out=d[i])
        top, res = s.max_depth, s.depth_resolution
        self._quantise(d, res, top)
        if self._faulty:
            u = np.ascontiguousarray(self._uniforms[slot, rows].T)
            drop, bad = s.dropout_rate, s.dropout_rate + s.corrupt_rate
            corrupt = self._quantise(u[4:8] * top, res, top)
            d = np.where(
                u[0:4] < drop, self._last_readings[:, idx], np.where(u[0:4] < bad, corrupt, d)
            )
        self._last_readings[:, idx] = d
        offsets = [p[2] for p in s.depth_positions]
        if len(set(offsets)) == 1:
            d -= offsets[0]
        else:
            for i, zz in enumerate(offsets):
                d[i] -= zz
        lo = np.maximum(np.minimum(d[0], d[1]), np.minimum(d[2], d[3]))
        hi = np.minimum(np.maximum(d[0], d[1]), np.maximum(d[2], d[3]))
        obs = self._obs64[:, :m] if m == self.num_envs else np.empty((10, m))
        np.add(lo, hi, out=obs[0])
        obs[0] *= 0.5
        # attitude (wrapped to [-pi, pi)), velocities, rates
        # attitude, velocities and rates: state + std * noise, rows 1-9 at once
        np.multiply(noise[4:13], self._obs_std[:, :m], out=obs[1:10])
        obs[1:10] += state[3:12]
        if s.pitch_bias:  # (theta + bias) + std * noise, as the single env adds them
            np.add(state[4] + s.pitch_bias, s.attitude_noise_std * noise[5], out=obs[2])
        ang = obs[1:4]
        inside = (ang >= -math.pi) & (ang < math.pi)
        if not inside.all():
            wrapped = ang + math.pi
            wrapped %= _TWO_PI
            wrapped -= math.pi
            ang[...] = np.where(inside, ang, wrapped)
        # instruments saturate at the space's bounds (wrapped angles are within theirs)
        for rows_, low, high in self._saturation:
            np.maximum(obs[rows_], low, out=obs[rows_])
            np.minimum(obs[rows_], high, out=obs[rows_])
        out = self._obs
        n_act = self._n_act
        if isinstance(idx, slice):
            out[:, :10] = obs.T
            out[:, 10 : 10 + n_act] = self._last_action.T
            k0 = int(k[0])
            if (k == k0).all():  # sub-envs in step: one row of the preview for all
                out[:, 10 + n_act :] = self._ref_windows32[k0]
            else:
                out[:, 10 + n_act :] = self._ref_windows32[k]
        else:
            block = np.empty((m, self._n_obs), dtype=np.float32)
            block[:, :10] = obs.T
            block[:, 10 : 10 + n_act] = self._last_action[:, idx].T
            block[:, 10 + n_act :] = self._ref_windows32[k]
            out[idx] = block

    @staticmethod
    def _quantise(v: np.ndarray, resolution: float, top: float) -> np.ndarray:
        """sensors.quantise in place over an array: saturate to [0, top], round to the resolution."""
        np.maximum(v, 0.0, out=v)
        np.minimum(v, top, out=v)
        if resolution > 0.0:
            v /= resolution
            v += 0.5
            np.floor(v, out=v)
            v *= resolution
        return v

    # -------------------------------------------------------------------- reset
    def _reset_envs(
        self, idx: np.ndarray, seeds: Sequence[int | None] | None, observe: bool = True
    ) -> None:
        """Reset the sub-envs ``idx`` (``env.reset``), drawing from each one's generator.

        With ``observe=False`` the caller observes them later (in its own full pass).
        """
        m = len(idx)
        u = np.empty((3, m))
        rand = np.empty((len(self._rand_keys), m))
        gm = np.zeros((3, m))
        # rng.uniform(-1, 1, k) is -1 + 2 * rng.random(k) (numpy's lower + range * U),
        # the same numbers at a fraction of the call's cost (the equivalence tests
        # compare them with the single env's uniform draws)
        rngs, n_rand, gauss = (
            self._rngs,
            len(self._rand_keys),
            self._has_current and self._gm_std > 0.0,
        )
        for col, i in enumerate(idx.tolist()):
            seed = None if seeds is None else seeds[col]
            if seed is not None:
                rngs[i], self._seeds[i] = seeding.np_random(seed)
            rng = rngs[i] or self._rng(i)
            u[:, col] = rng.random(3)
            if n_rand:
                rand[:, col] = rng.random(n_rand)
            if gauss:
                gm[:, col] = rng.standard_normal(3)
        u *= 2.0
        u += -1.0
        if n_rand:
            rand *= 2.0
            rand += -1.0
        ang = self.initial_angle_spread / _DEG
        s = np.zeros((12, m))
        s[2] = self.reference[0] + self.initial_depth_spread * u[0]
        s[3] = ang * u[1]
        s[4] = ang * u[2]
        self._state[:, idx] = s
        self._thrust[:, idx] = 0.0
        self._k[idx] = 0
        if self._rand_keys:
            factors = {k: np.full(m, self.mismatch[k]) for k in self.mismatch}
            for row, key in enumerate(self._rand_keys):
                factors[key] = factors.get(key, 1.0) * (1.0 + self.randomize[key] * rand[row])
            self._pc.assign(_PlantConstants(self.vehicle, factors, m), idx)
            self._update_force_columns()
            for j, key in enumerate(_FACTOR_KEYS):
                if key in factors:
                    self._factors[j, idx] = factors[key]
        if self._has_current:
            self._gm[:, idx] = self._gm_std * gm
            self._cur[:, idx] = self._cur_velocity + self._gm[:, idx]
        self._queue[:, :, idx] = 0.0
        # sensors' memory: the noise-free quantised readings of the starting pose
        cf, sf = np.cos(s[3]), np.sin(s[3])
        ct, st = np.cos(s[4]), np.sin(s[4])
        a, b, c = -st, ct * sf, ct * cf
        d = np.empty((4, m))
        for i, (x, y, zz) in enumerate(self.sensor.depth_positions):
            np.add(s[2] + a * x + b * y, c * zz, out=d[i])
        self._last_readings[:, idx] = self._quantise(
            d, self.sensor.depth_resolution, self.sensor.max_depth
        )
        self._last_action[:, idx] = 0.0
        if observe:
            self._observe(idx)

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
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"seed must be None, an int or a list of num_envs={n} seeds, "
                    f"got a list of length {len(seeds)}"
                )
        mask = None if options is None else options.get("reset_mask")
        if mask is None:
            idx = self._all
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({n},) with at least "
                    f"one True, got {mask!r}"
                )
            idx = np.flatnonzero(mask)
            if seeds is not None:
                seeds = [seeds[i] for i in idx.tolist()]
        self._done[idx] = False
        self._needs_reset = False
        if self._envs is not None:
            info: dict[str, Any] = {}
            for col, i in enumerate(idx.tolist()):
                self._obs[i], env_info = self._envs[i].reset(
                    seed=None if seeds is None else seeds[col]
                )
                self._k[i] = 0
                info = self._add_info(info, env_info, i)
            return self._obs.copy(), info
        self._reset_envs(idx, seeds)
        reset_mask = np.zeros(n, dtype=bool)
        reset_mask[idx] = True
        info = self._info(
            np.zeros(n, dtype=bool), reset_mask, None, mask=None if mask is None else reset_mask
        )
        return self._obs.copy(), info

    # --------------------------------------------------------------------- step
    def step(
        self, actions: Any, *, raw_infos: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env; see the class notes for actions and autoreset.

        ``raw_infos=True`` (scalar backend only, for :mod:`rov_gym.sb3_vec`) returns the
        sub-envs' own info dicts and a dict of final (obs, info) instead of the vector info.
        """
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        n = self.num_envs
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (n, self._n_act):
            raise ValueError(
                f"actions must have shape {(n, self._n_act)} (num_envs, n_act) for "
                f"{self.action_mode!r} mode ({'[T3, T4]' if self.action_mode == 'vertical' else '[T1, T2, T3, T4]'} "
                f"per sub-env), got shape {a.shape}"
            )
        mode = self.autoreset_mode
        resetting = self._done if mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        if mode == AutoresetMode.DISABLED and self._done.any():
            raise RuntimeError(
                f"sub-envs {np.flatnonzero(self._done).tolist()} have finished; with "
                "autoreset_mode='disabled' reset them with reset(options={'reset_mask': mask}) "
                "before stepping them again"
            )
        finite = np.isfinite(a)
        if not finite.all():
            bad = np.flatnonzero(~finite.all(axis=1) & ~resetting)
            if len(bad):
                raise ValueError(
                    f"actions must be finite, got {a[bad].tolist()} for sub-envs {bad.tolist()}"
                )
            a = np.where(finite, a, 0.0)  # ignored rows of sub-envs being reset
        if self._envs is not None:
            if raw_infos:
                return self._step_scalar_raw(a, resetting)
            return self._step_scalar(a, resetting)
        if np.abs(a).max() <= 1.0:  # (finite) the common case: nothing to clip
            values, clipped = a, np.zeros(n, dtype=bool)
        else:
            values = np.clip(a, -1.0, 1.0)
            clipped = (values != a).any(axis=1)
        values = values.T  # (n_act, N)
        command = np.zeros((4, n))
        lo, hi = self._active[0], self._active[-1] + 1
        if hi - lo == len(self._active):  # contiguous thrusters: a slice, no fancy index
            np.multiply(values, self._thrust_limit, out=command[lo:hi])
        else:
            command[list(self._active)] = values * self._thrust_limit
        self._last_action[:] = values
        if self._delay_steps:
            slot = self._queue[self._queue_at]
            slot[:], command = command, slot.copy()
            self._queue_at = (self._queue_at + 1) % self._delay_steps

        with np.errstate(all="ignore"):  # a vehicle far out of the pool may overflow
            old = self._state
            new = self._integrate(old, self._thrust, command)
        e = self._decay_end
        thrust = self._thrust
        thrust -= command
        thrust *= e
        thrust += command
        self._k += 1
        k = self._k
        # the single env's test: sum(state) not finite (rows added one after another)
        nonfinite = ~np.isfinite(np.add.reduce(new, axis=0))
        if nonfinite.any():
            new[:, nonfinite] = old[:, nonfinite]  # keep the last finite state
        self._state = new
        z, theta = new[2], new[4]
        # (sub-envs being reset stepped once past their end: their numbers are discarded)
        err = z - self.reference[np.minimum(k, self.n_steps)]
        th = theta * _DEG
        # sum of T_i^2 (unused thrusters are exactly 0 N: their squares add exact zeros)
        j0, *rest = self._active
        t2 = thrust[j0] * thrust[j0]
        for j in rest:
            t2 += thrust[j] * thrust[j]
        cost = self.depth_weight * err * err
        cost += self.pitch_weight * th * th
        cost += self.thrust_weight * t2
        reward = -cost
        surfaced = z <= 0.0
        floor = z >= self.pool_depth
        terminated = surfaced | floor | nonfinite
        if nonfinite.any():
            reward[nonfinite] = -self._nonfinite_cost
        if terminated.any():
            reward[terminated] -= self._termination_penalty * (self.n_steps - k[terminated])
        truncated = (k >= self.n_steps) & ~terminated
        if self.max_episode_steps is not None:
            truncated |= k >= self.max_episode_steps

        if resetting.any():  # next-step autoreset: their first observation in the same pass
            self._reset_envs(np.flatnonzero(resetting), None, observe=False)
        self._observe(slice(None))
        reasons = None
        if terminated.any():
            reasons = np.full(n, None, dtype=object)
            reasons[floor] = "hit the floor"
            reasons[surfaced] = "surfaced"
            reasons[nonfinite] = "non-finite state"
        done = terminated | truncated
        final = None
        if mode == AutoresetMode.NEXT_STEP:
            if resetting.any():
                ridx = np.flatnonzero(resetting)
                reward[ridx] = 0.0
                terminated[ridx] = False
                truncated[ridx] = False
                clipped[ridx] = False
                if reasons is not None:
                    reasons[ridx] = None
                done[ridx] = False
            self._done = done
        elif mode == AutoresetMode.SAME_STEP and done.any():
            didx = np.flatnonzero(done)
            final_obs = np.full(n, None, dtype=object)
            for i in didx.tolist():
                final_obs[i] = self._obs[i].copy()
            final = final_obs, self._info(clipped, np.zeros(n, dtype=bool), reasons, mask=done)
            self._reset_envs(didx, None)
            resetting = done
            clipped = clipped & ~done
            if reasons is not None:
                reasons[didx] = None
        elif mode == AutoresetMode.DISABLED:
            self._done = done
        info = self._info(clipped, resetting, reasons)
        if final is not None:
            info["final_obs"], info["_final_obs"] = final[0], done.copy()
            info["final_info"], info["_final_info"] = final[1], done.copy()
        return self._obs.copy(), reward, terminated, truncated, info

    def _step_scalar(
        self, actions: np.ndarray, resetting: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """The scalar backend: each sub-env steps in Python floats, as ``SyncVectorEnv``."""
        obs, reward, terminated, truncated, infos, finals = self._step_scalar_raw(
            actions, resetting
        )
        info: dict[str, Any] = {}
        for i, env_info in enumerate(infos):
            if i in finals:
                final_obs, final_info = finals[i]
                info = self._add_info(info, {"final_obs": final_obs, "final_info": final_info}, i)
            info = self._add_info(info, env_info, i)
        return obs, reward, terminated, truncated, info

    def _step_scalar_raw(
        self, actions: np.ndarray, resetting: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict], dict[int, tuple]]:
        """Step the scalar backend; infos as a list of the sub-envs' own dicts, and for
        sub-envs reset in this step (same-step autoreset) their final (obs, info)."""
        n = self.num_envs
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        same_step = self.autoreset_mode == AutoresetMode.SAME_STEP
        limit = self.max_episode_steps
        infos: list[dict] = []
        finals: dict[int, tuple] = {}
        k = self._k
        for i, env in enumerate(self._envs):
            if resetting[i]:
                self._obs[i], env_info = env.reset()
                k[i] = 0
            else:
                obs, r, te, tr, env_info = env.step(actions[i])
                k[i] += 1
                if limit is not None and k[i] >= limit:
                    tr = True
                reward[i], terminated[i], truncated[i] = r, te, tr
                if same_step and (te or tr):
                    finals[i] = obs, env_info
                    obs, env_info = env.reset()
                    k[i] = 0
                self._obs[i] = obs
            infos.append(env_info)
        if not same_step:
            self._done = terminated | truncated
        return self._obs.copy(), reward, terminated, truncated, infos, finals

    # --------------------------------------------------------------------- info
    def _info(
        self,
        clipped: np.ndarray,
        reset: np.ndarray,
        reasons: np.ndarray | None,
        mask: np.ndarray | None = None,
    ) -> dict[str, Any]:
        """Infos in ``SyncVectorEnv``'s layout (``env._info`` per sub-env).

        ``reset`` marks sub-envs whose info is a reset info (with ``plant_factors``);
        ``reasons`` holds termination reasons (None where not terminated); ``mask``
        restricts every key to some sub-envs (for ``final_info``).
        """
        n = self.num_envs
        k = self._k
        present = np.ones(n, dtype=bool) if mask is None else mask
        state = self._state
        values = {
            "time": k * self.control_period,
            "depth": state[2].copy(),
            "depth_ref": self.reference[k],
            "pitch": state[4].copy(),
            "state": state.T.copy(),
            "thrust": (self._thrust if self._unit_gain else self._thrust * self._pc.gain).T.copy(),
            "action_clipped": clipped.copy(),
        }
        if mask is not None:
            for value in values.values():
                value[~mask] = 0
        info: dict[str, Any] = {}
        for key, value in values.items():
            info[key] = value
            info["_" + key] = present.copy()
        if reasons is not None:
            has = reasons != None  # noqa: E711  (elementwise over an object array)
            if mask is not None:
                has &= mask
            if has.any():
                out = np.full(n, None, dtype=object)
                out[has] = reasons[has]
                info["termination_reason"], info["_termination_reason"] = out, has
        if reset.any():
            factors = {}
            for j, key in enumerate(_FACTOR_KEYS):
                v = np.where(reset, self._factors[j], 0.0)
                factors[key], factors["_" + key] = v, reset.copy()
            info["plant_factors"], info["_plant_factors"] = factors, reset.copy()
        return info

    # ------------------------------------------------------------------ extras
    def plant(self, i: int) -> VehicleParams:
        """The simulated plant of sub-env ``i`` in its current episode (``env.plant``)."""
        if self._envs is not None:
            return self._envs[i].plant
        factors = {key: float(self._factors[j, i]) for j, key in enumerate(_FACTOR_KEYS)}
        used = set(self.mismatch) | set(self.randomize)
        return perturb(self.vehicle, {k: v for k, v in factors.items() if k in used})

    def render(self) -> tuple[Any, ...] | None:
        """A frame of every sub-env (``render_mode="rgb_array"``), drawn as the single env draws."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human' "
                'to gym.make_vec("PoseiBoT-Depth-v0", render_mode=...)'
            )
            return None
        if self._envs is not None:
            return tuple(env.render() for env in self._envs)
        frames = []
        for i in range(self.num_envs):
            env = self._mirrors.get(i)
            if env is None:  # a single env that shows sub-env i (its renderer keeps a trail)
                env = self._mirrors[i] = PoseiBoTDepthEnv(**self._kwargs)
            env._state = tuple(self._state[:, i].tolist())
            env._thrust = self._thrust[:, i].tolist()
            env._k = int(self._k[i])
            env._last_action = self._last_action[:, i].tolist()
            env.plant = self.plant(i)
            frames.append(env.render())
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        for env in [self._template, *(self._envs or ()), *self._mirrors.values()]:
            env.close()
