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
rewards, flags and info values, bit for bit. Three things make that hold:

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


class _PlantConstants:
    """Model constants of :func:`rov_gym.simulator.make_derivative` for M plants at once.

    Each attribute has a trailing axis of length M (1 for one shared plant), so that
    it broadcasts against ``(rows, N)`` state arrays. The arithmetic that builds each
    constant is the one ``make_derivative`` and ``_make_thrust_map`` apply to one plant.
    """

    def __init__(self, vehicle: VehicleParams, factors: Mapping[str, np.ndarray]) -> None:
        one = np.ones(len(next(iter(factors.values()))))
        f = {k: np.asarray(factors.get(k, one), dtype=float) for k in _FACTOR_KEYS}
        m = float(vehicle.mass)
        am = np.asarray(vehicle.added_mass)[:, None] * f["added_mass"]  # perturb: v * factor
        neg = -am  # xa, ya, za, ka, ma, na
        xa, ya, za = neg[0], neg[1], neg[2]
        j_arr = np.zeros((am.shape[1], 3, 3))
        for i in range(3):
            j_arr[:, i, i] = neg[3 + i]
        j_arr = np.asarray(vehicle.inertia)[None] + j_arr  # inertia + diag([ka, ma, na])
        self.ma = np.stack([xa, ya, za])  # (3, M)
        self.mass = m
        self.j = np.moveaxis(j_arr, 0, -1)  # (3, 3, M)
        self.r = np.moveaxis(np.linalg.inv(j_arr), 0, -1)
        self.im = np.stack([1.0 / (m + xa), 1.0 / (m + ya), 1.0 / (m + za)])
        self.dl = np.asarray(vehicle.linear_damping)[:, None] * f["damping"]  # (6, M)
        self.dq = np.asarray(vehicle.quadratic_damping)[:, None] * f["damping"]
        bu = vehicle.buoyancy * f["buoyancy"]
        self.wmb = vehicle.weight - bu  # (M,)
        cob = np.asarray(vehicle.center_of_buoyancy)[:, None] * f["center_of_buoyancy"]
        xbb, ybb, zbb = cob[0] * bu, cob[1] * bu, cob[2] * bu
        # zy, xz, yx of the Coriolis-like added-mass terms
        self.cyc = np.stack([za - ya, xa - za, ya - xa])
        # restoring moments as sums of signed products with A[6:9] = [-st, a32, a33]
        self.rest1 = np.stack([-ybb, -zbb, -xbb])  # times [a33, -st, a32]
        self.rest2 = np.stack([zbb, xbb, ybb])  # times [a32, a33, -st]
        self.gain = vehicle.thrust_gain * f["thrust_gain"]  # (M,)
        for g in self.gain.tolist():
            check_range("thrust_gain", g, low=0.0, low_inclusive=False, high=10.0)
        self.lmap = np.asarray(vehicle.thrust_map)[:, :, None] * self.gain  # (6, 4, M)

    FIELDS = ("ma", "j", "r", "im", "dl", "dq", "wmb", "cyc", "rest1", "rest2", "gain", "lmap")

    def broadcast(self, n: int) -> None:
        """Give every per-plant constant a trailing axis of length ``n`` (writable copies)."""
        for name in self.FIELDS:
            value = getattr(self, name)
            setattr(
                self, name, np.ascontiguousarray(np.broadcast_to(value, (*value.shape[:-1], n)))
            )

    def assign(self, other: _PlantConstants, idx: np.ndarray) -> None:
        """Put the M plants of ``other`` in the columns ``idx`` of this table."""
        for name in self.FIELDS:
            getattr(self, name)[..., idx] = getattr(other, name)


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
        **kwargs: Any,
    ) -> None:
        if (
            not isinstance(num_envs, (int, np.integer))
            or isinstance(num_envs, bool)
            or num_envs < 1
        ):
            raise ParameterError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ParameterError(
                f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                f"got {autoreset_mode!r}"
            ) from None
        if max_episode_steps is not None and (
            not isinstance(max_episode_steps, (int, np.integer))
            or isinstance(max_episode_steps, bool)
            or max_episode_steps < 1
        ):
            raise ParameterError(
                f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}"
            )
        # The single env validates every argument and is the template of each sub-env
        # (and the canvas that render() draws sub-envs on).
        self._template = env = PoseiBoTDepthEnv(**kwargs)
        n = self.num_envs = int(num_envs)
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
        self._n_obs = n_obs = 10 + n_act + p1
        bound = [6.0, math.pi, math.pi, math.pi] + [5.0] * 3 + [10.0] * 3 + [1.0] * n_act
        high = np.array(bound + [self.pool_depth] * p1)
        low = -high
        low[0], low[10 + n_act :] = -1.0, 0.0
        self._obs_low, self._obs_high = low[:, None], high[:, None]
        # reference windows: row k is what the observation shows at step k
        self._ref_windows = np.lib.stride_tricks.sliding_window_view(self.reference, p1)
        self._thrust_limit = float(self.vehicle.thrust_limit)
        self._termination_penalty = self.depth_weight * 1.0
        self._nonfinite_cost = (
            self.depth_weight * self.pool_depth**2
            + self.pitch_weight * 180.0**2
            + self.thrust_weight * 4 * self._thrust_limit**2
        )
        self._delay_steps = int(round(self.actuation_delay / self.control_period))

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
        base = {k: np.array([v]) for k, v in self.mismatch.items()} or {"thrust_gain": np.ones(1)}
        self._pc = _PlantConstants(self.vehicle, base)
        if self._rand_keys:
            self._pc.broadcast(n)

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
        pos = np.asarray(s.depth_positions)
        self._sx, self._sy, self._sz = pos[:, 0:1], pos[:, 1:2], pos[:, 2:3]  # (4, 1)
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
        self._normals = np.zeros((n, _BLOCK, self._n_normals))
        self._uniforms = np.zeros((n, _BLOCK, 8)) if self._faulty else None
        self._obs = np.zeros((n, n_obs), dtype=np.float32)
        self._done = np.zeros(n, dtype=bool)
        self._all = np.arange(n)
        self._rows3 = np.zeros((8, n))  # derivative workspace: stcf stsf cf sf ct st cp sp
        self._rot = np.zeros((9, n))  # rotation matrix J_1, row-major, row 3 = [-st a32 a33]
        self._quad = np.zeros((2, 4, n))
        self._needs_reset = True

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

    # ------------------------------------------------------------------ physics
    def _derivative(self, s: np.ndarray, tau: np.ndarray, cur: np.ndarray | None) -> np.ndarray:
        """d/dt of the (12, N) state ``s`` under (6, N) forces ``tau`` (eqs. 1 and 3).

        The batched form of :func:`rov_gym.simulator.make_derivative`, with the same
        per-element order of operations.
        """
        c = self._pc
        w = self._rows3
        a = self._rot
        q8 = self._quad.reshape(8, -1)
        np.cos(s[3:6], out=w[2:7:2])  # cf ct cp
        np.sin(s[3:6], out=w[3:8:2])  # sf st sp
        ct, st = w[4], w[5]
        np.multiply(st, w[2:4], out=w[0:2])  # stcf, stsf
        np.multiply(ct, w[3:1:-1], out=a[7:9])  # a32 = ct sf, a33 = ct cf
        np.multiply(w[6:8], ct, out=a[0:4:3])  # a11 = cp ct, a21 = sp ct
        np.multiply(w[6:8, None], w[None, 0:4], out=self._quad)  # [cp, sp] x [stcf stsf cf sf]
        np.add(q8[0:3:2], q8[7:4:-2], out=a[2:5:2])  # a13 = cp stcf + sp sf, a22 = cp cf + sp stsf
        np.subtract(
            q8[1:5:3], q8[6:2:-3], out=a[1:6:4]
        )  # a12 = cp stsf - sp cf, a23 = sp stcf - cp sf
        np.negative(st, out=a[6])
        a3 = a.reshape(3, 3, -1)
        out = np.empty_like(s)
        lin = s[6:9]
        ang = s[9:12]
        # eq. (1): position rates J_1 nu_1; row 3 sums (a32 v + a33 w) - st u
        prod = (a3 * lin[None]).reshape(9, -1)
        np.add(prod[0:4:3], prod[1:5:3], out=out[0:2])
        out[0:2] += prod[2:6:3]
        np.add(prod[7], prod[8], out=out[2])
        out[2] += prod[6]
        if cur is None:
            nur = lin
        else:  # nu_c = J_1^T v_c
            nuc = a3[0] * cur[0]
            nuc += a3[1] * cur[1]
            nuc += a3[2] * cur[2]
            nur = lin - nuc
        k = c.mass * lin
        k += c.ma * nur
        h = c.j[:, 0] * ang[0]
        h += c.j[:, 1] * ang[1]
        h += c.j[:, 2] * ang[2]
        ang_a = ang[[1, 2, 0]]  # q r p
        ang_b = ang[[2, 0, 1]]  # r p q
        # eq. (3), rotational rows: tau - C nu - D nu - g
        f = tau[3:6] - ang_a * h[[2, 0, 1]]
        f += ang_b * h[[1, 2, 0]]
        t3 = c.cyc * nur[[1, 0, 0]]
        t3 *= nur[[2, 2, 1]]
        f -= t3
        f -= (c.dl[3:6] + c.dq[3:6] * np.abs(ang)) * ang
        f += c.rest1 * a[[8, 6, 7]]
        f += c.rest2 * a[[7, 8, 6]]
        rf = c.r[:, 0] * f[0]
        rf += c.r[:, 1] * f[1]
        rf += c.r[:, 2] * f[2]
        out[9:12] = rf
        # eq. (3), translational rows
        g = tau[0:3] - ang_a * k[[2, 0, 1]]
        g += ang_b * k[[1, 2, 0]]
        g -= (c.dl[0:3] + c.dq[0:3] * np.abs(nur)) * nur
        g += c.wmb * a[6:9]
        np.multiply(g, c.im, out=out[6:9])
        # eq. (1): Euler angle rates J_2 nu_2
        p, qq, r = ang[0], ang[1], ang[2]
        qf = qq * w[3:1:-1]  # q sf, q cf
        rf2 = r * w[2:4]  # r cf, r sf
        qs = qf[0] + rf2[0]
        ict = 1.0 / ct
        np.multiply(qs, ict, out=out[5])
        np.multiply(qs * st, ict, out=out[3])
        out[3] += p
        np.subtract(qf[1], rf2[1], out=out[4])
        return out

    def _force(self, thrust: np.ndarray) -> np.ndarray:
        """tau = g L T (6, N) for (4, N) thrusts, summed in the order of ``_make_thrust_map``."""
        lm = self._pc.lmap
        tau = lm[:, 0] * thrust[0]
        tau += lm[:, 1] * thrust[1]
        tau += lm[:, 2] * thrust[2]
        tau += lm[:, 3] * thrust[3]
        return tau

    def _integrate(self, s: np.ndarray, thrust0: np.ndarray, command: np.ndarray) -> np.ndarray:
        """One control period of RK4 with the exact thruster lag (``Integrator.step``)."""
        f = self._derivative
        cur = self._cur if self._has_current else None
        h = self._h
        hh = 0.5 * h
        h6 = h / 6.0
        tau_c = self._force(command)
        dtau = self._force(thrust0 - command)
        for e0, e1, e2 in self._decay:
            tau1 = tau_c + e1 * dtau
            k1 = f(s, tau_c + e0 * dtau, cur)
            k2 = f(s + hh * k1, tau1, cur)
            k3 = f(s + hh * k2, tau1, cur)
            k4 = f(s + h * k3, tau_c + e2 * dtau, cur)
            k2 += k3
            k2 *= 2.0
            k2 += k1
            k2 += k4
            k2 *= h6
            s = s + k2
        return s

    # ------------------------------------------------------------------ sensors
    def _refill(self, idx: np.ndarray) -> None:
        """Draw the next block of random numbers for the sub-envs ``idx`` (``env._draws``)."""
        for i in idx.tolist():
            rng = self._rng(i)
            rng.standard_normal(out=self._normals[i])
            if self._faulty:
                rng.random(out=self._uniforms[i])

    def _observe(self, idx: np.ndarray | slice) -> None:
        """Observations of the sub-envs ``idx`` into ``self._obs`` (``env._observe``)."""
        s = self.sensor
        k = self._k[idx]
        j = k % _BLOCK
        rows = self._all[idx]
        fresh = j == 0
        if fresh.any():
            self._refill(rows[fresh])
        noise = self._normals[rows, j].T  # (n_normals, M)
        if self._gm_std > 0.0:
            g = self._gm_decay * self._gm[:, idx]
            g += self._gm_drive * noise[13:16]
            self._gm[:, idx] = g
            self._cur[:, idx] = self._cur_velocity + g
        state = self._state[:, idx]
        m = state.shape[1]
        trig = np.empty((2, 2, m))
        np.cos(state[3:5], out=trig[0])  # cf ct
        np.sin(state[3:5], out=trig[1])  # sf st
        cf, ct, sf, st = trig[0, 0], trig[0, 1], trig[1, 0], trig[1, 1]
        # sensors.DepthSensorArray.read: four readings, faults, median-of-four fusion
        d = state[2] + (-st) * self._sx
        d += (ct * sf) * self._sy
        d += (ct * cf) * self._sz
        d += s.depth_bias
        d += s.depth_noise_std * noise[0:4]
        top, res = s.max_depth, s.depth_resolution
        d = self._quantise(d, res, top)
        if self._faulty:
            u = self._uniforms[rows, j].T  # (8, M)
            drop, bad = s.dropout_rate, s.dropout_rate + s.corrupt_rate
            corrupt = self._quantise(u[4:8] * top, res, top)
            d = np.where(
                u[0:4] < drop, self._last_readings[:, idx], np.where(u[0:4] < bad, corrupt, d)
            )
        self._last_readings[:, idx] = d
        d -= self._sz
        lo = np.minimum(d[0::2], d[1::2])
        hi = np.maximum(d[0::2], d[1::2])
        obs = np.empty((self._n_obs, m))
        np.add(np.maximum(lo[0], lo[1]), np.minimum(hi[0], hi[1]), out=obs[0])
        obs[0] *= 0.5
        # attitude (wrapped to [-pi, pi)), velocities, rates
        ang = state[3:6] + self._pitch_bias
        ang += s.attitude_noise_std * noise[4:7]
        inside = (ang >= -math.pi) & (ang < math.pi)
        wrapped = ang + math.pi
        wrapped %= _TWO_PI
        wrapped -= math.pi
        obs[1:4] = np.where(inside, ang, wrapped)
        np.add(state[6:9], s.velocity_noise_std * noise[7:10], out=obs[4:7])
        np.add(state[9:12], s.rate_noise_std * noise[10:13], out=obs[7:10])
        n_act = self._n_act
        obs[10 : 10 + n_act] = self._last_action[:, idx]
        obs[10 + n_act :] = self._ref_windows[k].T
        np.clip(obs, self._obs_low, self._obs_high, out=obs)
        self._obs[idx] = obs.T

    @staticmethod
    def _quantise(v: np.ndarray, resolution: float, top: float) -> np.ndarray:
        """sensors.quantise over an array: saturate to [0, top], round to the resolution."""
        v = np.clip(v, 0.0, top)
        if resolution > 0.0:
            v /= resolution
            v += 0.5
            np.floor(v, out=v)
            v *= resolution
        return v

    # -------------------------------------------------------------------- reset
    def _reset_envs(self, idx: np.ndarray, seeds: Sequence[int | None] | None) -> None:
        """Reset the sub-envs ``idx`` (``env.reset``), drawing from each one's generator."""
        m = len(idx)
        u = np.empty((3, m))
        rand = np.empty((len(self._rand_keys), m))
        gm = np.zeros((3, m))
        for col, i in enumerate(idx.tolist()):
            seed = None if seeds is None else seeds[col]
            if seed is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(seed)
            rng = self._rng(i)
            u[:, col] = rng.uniform(-1.0, 1.0, 3)
            if self._rand_keys:
                rand[:, col] = rng.uniform(-1.0, 1.0, len(self._rand_keys))
            if self._has_current and self._gm_std > 0.0:
                gm[:, col] = rng.standard_normal(3)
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
            self._pc.assign(_PlantConstants(self.vehicle, factors), idx)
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
        d = s[2] + (-st) * self._sx
        d += (ct * sf) * self._sy
        d += (ct * cf) * self._sz
        self._last_readings[:, idx] = self._quantise(
            d, self.sensor.depth_resolution, self.sensor.max_depth
        )
        self._last_action[:, idx] = 0.0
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
        self._reset_envs(idx, seeds)
        self._done[idx] = False
        self._needs_reset = False
        reset_mask = np.zeros(n, dtype=bool)
        reset_mask[idx] = True
        info = self._info(
            np.zeros(n, dtype=bool), reset_mask, None, mask=None if mask is None else reset_mask
        )
        return self._obs.copy(), info

    # --------------------------------------------------------------------- step
    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env; see the class notes for actions and autoreset."""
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
        values = np.clip(a, -1.0, 1.0)
        clipped = (values != a).any(axis=1)
        values = values.T  # (n_act, N)
        command = np.zeros((4, n))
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
        total = new[0].copy()
        for row in new[1:]:
            total += row  # sequential, as sum() of the single env
        nonfinite = ~np.isfinite(total)
        if nonfinite.any():
            new[:, nonfinite] = old[:, nonfinite]  # keep the last finite state
        self._state = new
        z, theta = new[2], new[4]
        err = z - self.reference[k]
        th = theta * _DEG
        t2 = thrust[0] * thrust[0]
        t2 += thrust[1] * thrust[1]
        t2 += thrust[2] * thrust[2]
        t2 += thrust[3] * thrust[3]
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

        if resetting.any():
            stepped = np.flatnonzero(~resetting)
            if len(stepped):
                self._observe(stepped)
        else:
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
                self._reset_envs(ridx, None)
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
            "thrust": (self._thrust * self._pc.gain).T.copy(),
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
        factors = {key: float(self._factors[j, i]) for j, key in enumerate(_FACTOR_KEYS)}
        return perturb(
            self.vehicle,
            {k: v for k, v in factors.items() if k in self.mismatch or k in self.randomize},
        )

    def render(self) -> tuple[Any, ...] | None:
        """Frames of every sub-env, drawn by the single env's renderer (``render_mode``)."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human' "
                'to gym.make_vec("PoseiBoT-Depth-v0", render_mode=...)'
            )
            return None
        env = self._template
        frames = []
        for i in range(self.num_envs):
            env._state = tuple(self._state[:, i].tolist())
            env._thrust = self._thrust[:, i].tolist()
            env._k = int(self._k[i])
            env._last_action = self._last_action[:, i].tolist()
            env.plant = self.plant(i)
            frames.append(env.render())
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        self._template.close()
