"""N PoseiBoT vehicles of one task, stepped by the compiled kernel: the state both envs share.

:class:`Simulation` holds the per-sub-env arrays of :mod:`rov_gym.kernel` (true state,
lagged thrust, last action, sensor memory and current in one row per sub-env; the step
counter, the delay queue, the random draws, the plant constants and the reference),
resets sub-envs from their generators and steps them. :class:`rov_gym.env.PoseiBoTDepthEnv`
is a simulation of one vehicle, :class:`rov_gym.vector.PoseiBoTDepthVectorEnv` one of N;
the env classes own the spaces, the generators and the Gymnasium conventions.

Random draws
------------
A sub-env consumes its generator in a fixed order, so that a seed fixes an episode:
at reset three uniforms in [-1, 1) (start depth offset, roll, pitch), one more per
``randomize`` key (sorted), five for ``random_dive``, three standard normals for a
Gauss-Markov current, then a block of ``BLOCK`` x 13 standard normals (16 with a
Gauss-Markov current) and, for faulty pressure sensors, ``BLOCK`` x 8 uniforms; each
observation takes the next row of the block, and a new block is drawn when one is
used up. The blocks are drawn inside the compiled step, from the generator's own bit
generator with numpy's algorithms (:func:`rov_gym.kernel.draw_block`), so they cost no
Python call and run on numba's threads. Sub-env ``i`` of a batch and a single env given
the same generator therefore see the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rov_gym import kernel
from rov_gym.config import RANDOM_DIVE_KEYS, TaskConfig, lspb_from_unit
from rov_gym.errors import ResetNeeded
from rov_gym.loop_randomization import draw as loop_draw
from rov_gym.loop_randomization import episode_config, max_delay_steps
from rov_gym.state import SimState
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import MISMATCH_FIELDS, VehicleParams, perturb

#: From this many sub-envs on, the step runs on numba's threads (``kernel.advance_parallel``):
#: below it the threads' start-up costs more than they save.
PARALLEL_MIN = 256
#: Resets of this many sub-envs at once or more run on the threads; fewer (the few that
#: finish at a step under autoreset) run on the calling thread, which is cheaper than
#: waking the threads for them.
PARALLEL_RESET_MIN = 128
#: The keys of every info, in order (``PoseiBoTDepthEnv``'s docstring documents them).
INFO_KEYS = (
    "time",
    "step",
    "depth",
    "depth_ref",
    "pitch",
    "state",
    "thrust",
    "current",
    "action_clipped",
    "termination_reason",
    "plant_factors",
)
_EVERY = slice(None)
_X = slice(kernel.S_X, kernel.S_X + 12)
_THRUST = slice(kernel.S_THRUST, kernel.S_THRUST + 4)
_CURRENT = slice(kernel.S_CURRENT, kernel.S_CURRENT + 3)
_GM = slice(kernel.S_GM, kernel.S_GM + 3)


class Simulation:
    """``n`` sub-envs of the task ``config`` (see the module docstring).

    Parameters
    ----------
    config:
        The validated task.
    n:
        Number of sub-envs.
    parallel:
        Use numba's threads for the step; ``None``: from :data:`PARALLEL_MIN` sub-envs on.
        The numbers are the same either way.
    """

    def __init__(self, config: TaskConfig, n: int, parallel: bool | None = None) -> None:
        self.config = c = config
        self.n = n
        self.cfg = c.kernel_constants()
        self.sim = np.zeros((n, kernel.N_SIM))
        if c.current is not None:
            self.sim[:, _CURRENT] = c.current["velocity"]
        self.k = np.zeros(n, dtype=np.int64)
        self.queue = np.zeros((n, max(1, max_delay_steps(c)), 4))
        # the task's constants per sub-env: one row, or one per sub-env when the loop
        # (control period, delay) is drawn per episode (rov_gym.loop_randomization)
        self.cfg_rows = np.tile(self.cfg, (n if c.randomize_loop else 1, 1))
        self.dt = np.full(n, c.control_period)
        self.delay_steps = np.full(n, c.delay_steps, dtype=np.int64)
        self.normals = np.zeros((n, kernel.BLOCK, c.n_normals))
        self.uniforms = np.zeros((n, kernel.BLOCK if c.faulty else 1, kernel.N_UNIFORMS))
        # each sub-env's generator, as the kernel draws from it (kernel.generator_row);
        # the generators are kept here so that the addresses in the rows stay valid
        self.gens = np.zeros((n, kernel.N_GEN), dtype=np.int64)
        self._generators: list[np.random.Generator | None] = [None] * n
        self._rand_keys = sorted(c.randomize)
        base_factors = [c.mismatch.get(key, 1.0) for key in MISMATCH_FIELDS]
        self.factors = np.tile(np.array(base_factors), (n, 1))
        self.plant_rows = np.tile(kernel.plant_vector(c.plant), (n if c.randomize else 1, 1))
        self.ref = np.tile(c.reference, (n if c.random_dive or c.randomize_loop else 1, 1))
        self.trajectories: list[LSPB] = [c.trajectory] * n
        self.obs = np.zeros((n, c.n_obs), dtype=np.float32)
        self.out = np.zeros((n, kernel.N_OUT))
        self._all = np.ones(n, dtype=bool)
        self.parallel = n >= PARALLEL_MIN if parallel is None else bool(parallel)

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        idx: Sequence[int] | np.ndarray,
        rngs: Sequence[np.random.Generator],
        trajectory: LSPB | None = None,
    ) -> None:
        """Start a new episode in the sub-envs ``idx``, ``rngs[j]`` drawing for ``idx[j]``.

        ``trajectory`` (checked by the caller with ``config.check_dive``) replaces the
        task's dive in these episodes; a ``random_dive`` draw is still taken and
        discarded, so that the other draws stay those of the seed.
        """
        c = self.config
        idx = np.asarray(idx, dtype=np.int64)
        m = len(idx)
        if trajectory is None and self.fresh_resets_ok(idx, rngs):
            # the common case, drawn and written by the kernel alone (the same numbers)
            kernel.fresh_resets(
                idx, self.sim, self.k, self.queue, self.normals, self.uniforms, self.gens,
                self.ref, self.cfg_rows, self.obs, self.out,
            )  # fmt: skip
            return
        if trajectory is not None and self.ref.shape[0] == 1 and self.n > 1:
            self.ref = np.tile(self.ref, (self.n, 1))  # sub-envs no longer share one reference
        u = np.empty((m, 3))
        gm = np.empty((m, 3)) if c.gauss_markov else None
        for j, i in enumerate(idx.tolist()):
            rng = rngs[j]
            u[j] = rng.uniform(-1.0, 1.0, 3)
            if self._rand_keys:
                self._draw_plant(i, rng)
            dive = self._draw_dive(i, rng, trajectory)
            if gm is not None:
                gm[j] = rng.standard_normal(3)
            if c.randomize_loop:  # after every other draw: the option moves none of them
                self._draw_loop(i, rng, dive)
            if rng is not self._generators[i]:
                self.use_generator(i, rng)
        self._start_pose(idx, u, gm)
        s = self.sim
        self.k[idx] = 0
        self.queue[idx] = 0.0
        self.out[idx] = 0.0
        parallel = self.parallel and m >= PARALLEL_RESET_MIN
        run = kernel.reset_observe_parallel if parallel else kernel.reset_observe
        run(idx, s, self.k, self.normals, self.uniforms, self.gens, self.ref, self.cfg_rows,
            self.obs)  # fmt: skip

    def _draw_plant(self, i: int, rng: np.random.Generator) -> None:
        """Sub-env ``i``'s plant for its episode: each randomized factor drawn from ``rng``
        times its mismatch factor."""
        c = self.config
        draws = rng.uniform(-1.0, 1.0, len(self._rand_keys)).tolist()
        factors = dict(c.mismatch)
        for key, d in zip(self._rand_keys, draws, strict=True):
            factors[key] = factors.get(key, 1.0) * (1.0 + c.randomize[key] * d)
        self.factors[i] = [factors.get(key, 1.0) for key in MISMATCH_FIELDS]
        self.plant_rows[i] = kernel.plant_vector(perturb(c.vehicle, factors))

    def _draw_dive(self, i: int, rng: np.random.Generator, trajectory: LSPB | None) -> LSPB:
        """Sub-env ``i``'s dive for its episode (a ``random_dive`` draw from ``rng`` is
        taken even when ``trajectory`` replaces it), its reference rewritten if it changed."""
        c = self.config
        dive = c.trajectory
        if c.random_dive is not None:
            dive = lspb_from_unit(c.random_dive, rng.uniform(-1.0, 1.0, len(RANDOM_DIVE_KEYS)))
        if trajectory is not None:
            dive = trajectory
        if dive is not self.trajectories[i]:
            self.trajectories[i] = dive
            row = i if self.ref.shape[0] > 1 else 0
            self.ref[row] = c.reference if dive is c.trajectory else c.reference_of(dive)
        return dive

    def _start_pose(self, idx: np.ndarray, u: np.ndarray, gm: np.ndarray | None) -> None:
        """The sub-envs ``idx`` at rest at the reference's start depth plus the offsets
        drawn (``u`` in [-1, 1]: depth, roll, pitch), and the water current: its constant
        part plus its Gauss-Markov part (``gm``: standard normal draws, or ``None``)."""
        c = self.config
        ref0 = self.ref[idx, 0] if self.ref.shape[0] > 1 else self.ref[0, 0]
        s = self.sim
        s[idx] = 0.0
        s[idx, kernel.S_X + 2] = ref0 + c.initial_depth_spread * u[:, 0]
        ang = np.radians(c.initial_angle_spread)
        s[idx, kernel.S_X + 3] = ang * u[:, 1]
        s[idx, kernel.S_X + 4] = ang * u[:, 2]
        if c.current is not None:
            s[idx, _CURRENT] = c.current["velocity"]
        if gm is not None:
            s[idx, _GM] = c.current["gauss_markov_std"] * gm
            s[idx, _CURRENT] += s[idx, _GM]

    def _draw_loop(self, i: int, rng: np.random.Generator, dive: LSPB) -> None:
        """Sub-env ``i``'s control period and delay for its new episode, and what they set:
        its constants row and its reference sampled every period (padded with the end)."""
        dt, delay = loop_draw(rng, self.config)
        episode = episode_config(self.config, dt, delay)
        self.dt[i], self.delay_steps[i] = dt, delay
        self.cfg_rows[i] = episode.kernel_constants()
        ref = episode.reference_of(dive)
        self.ref[i, : ref.size] = ref
        self.ref[i, ref.size :] = ref[-1]

    def fresh_resets_ok(
        self, idx: np.ndarray, rngs: Sequence[np.random.Generator] | None = None
    ) -> bool:
        """Whether the kernel alone can reset the sub-envs ``idx`` (:func:`kernel.fresh_reset`):
        the task's own plant and dive (no ``randomize``, no ``random_dive``, no dive given at
        an earlier reset) and, if ``rngs`` are given, the generators they already draw from."""
        c = self.config
        if self._rand_keys or c.random_dive is not None or c.randomize_loop:
            return False
        own = self.config.trajectory
        gens = self._generators
        for j, i in enumerate(idx.tolist()):
            if self.trajectories[i] is not own or gens[i] is None:
                return False
            if rngs is not None and rngs[j] is not gens[i]:
                return False
        return True

    def use_generator(self, i: int, rng: np.random.Generator) -> None:
        """Let sub-env ``i`` draw its noise from ``rng`` (the kernel calls its bit generator)."""
        if rng is not self._generators[i]:
            self.gens[i] = kernel.generator_row(rng)
            self._generators[i] = rng

    def _check_ready(self, mask: np.ndarray | None) -> None:
        # a sub-env never reset has no generator: the kernel must not draw through a null
        # address (the envs refuse to step before reset; this guards direct use)
        missing = self.gens[:, kernel.G_STATE] == 0
        if missing.any() and (mask is None or (missing & mask).any()):
            raise ResetNeeded(
                f"sub-envs {np.flatnonzero(missing).tolist()} have never been reset; call "
                "reset() for them before stepping"
            )

    def __getstate__(self) -> dict[str, Any]:
        # the generator rows are addresses in this process: rebuilt from the generators
        state = self.__dict__.copy()
        state["gens"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.gens = np.zeros((self.n, kernel.N_GEN), dtype=np.int64)
        for i, rng in enumerate(self._generators):
            if rng is not None:
                self.gens[i] = kernel.generator_row(rng)

    # ------------------------------------------------------------------ step
    def step(
        self, actions: np.ndarray, mask: np.ndarray | None = None, fresh: np.ndarray | None = None
    ) -> None:
        """One control period of the sub-envs where ``mask`` is True (default: all).

        ``actions`` is a C-contiguous float64 ``(n, n_act)`` array of finite values (rows
        of sub-envs not stepped are ignored). Each sub-env draws from the generator it
        was last reset with. The sub-envs where ``fresh`` is True (and ``mask`` False)
        are reset instead, right after the step's pass (``kernel.fresh_resets``), as
        :meth:`reset` would with their own generators (the caller checks
        :meth:`fresh_resets_ok`). The results are in
        :attr:`obs` and :attr:`out` (``kernel.O_*`` columns).
        """
        self._check_ready(mask)
        run = kernel.advance_parallel if self.parallel else kernel.advance
        run(
            self._all if mask is None else mask, actions, self.sim, self.k, self.queue,
            self.normals, self.uniforms, self.gens, self.plant_rows, self.ref, self.cfg_rows,
            self.obs, self.out,
        )  # fmt: skip
        if fresh is not None and mask is not None:
            idx = np.flatnonzero(fresh & ~mask)
            if idx.size:
                parallel = self.parallel and idx.size >= PARALLEL_RESET_MIN
                reset = kernel.fresh_resets_parallel if parallel else kernel.fresh_resets
                reset(
                    idx, self.sim, self.k, self.queue, self.normals, self.uniforms, self.gens,
                    self.ref, self.cfg_rows, self.obs, self.out,
                )  # fmt: skip

    def step_one(self, actions: np.ndarray, rng: np.random.Generator) -> None:
        """:meth:`step` of a simulation of one sub-env, drawing from ``rng`` (the single
        env's ``np_random``, which a user may have replaced since the reset)."""
        if rng is not self._generators[0]:
            if self._generators[0] is None:
                self._check_ready(None)
            self.use_generator(0, rng)
        kernel.advance(
            self._all, actions, self.sim, self.k, self.queue, self.normals, self.uniforms,
            self.gens, self.plant_rows, self.ref, self.cfg_rows, self.obs, self.out,
        )  # fmt: skip

    # ------------------------------------------------------------------ results
    @property
    def reward(self) -> np.ndarray:
        return self.out[:, kernel.O_REWARD]

    @property
    def terminated(self) -> np.ndarray:
        return self.out[:, kernel.O_TERMINATED] != 0.0

    @property
    def truncated(self) -> np.ndarray:
        return self.out[:, kernel.O_TRUNCATED] != 0.0

    def gain(self, i: int) -> float:
        """Thrust gain of sub-env ``i``'s plant."""
        return self.plant_rows[i if self.plant_rows.shape[0] > 1 else 0, kernel.P_GAIN]

    def _commands(self) -> np.ndarray:
        out = np.zeros((self.n, 4))
        n_act = self.config.n_act
        last = self.sim[:, kernel.S_LAST : kernel.S_LAST + n_act]
        out[:, list(self.config.active)] = last * self.cfg[kernel.C_LIMIT]
        return out

    def info_one(self, i: int) -> dict[str, Any]:
        """Sub-env ``i``'s info, as numpy scalars and arrays (:data:`INFO_KEYS`)."""
        s = self.sim[i]
        k = self.k[i]
        o = self.out[i]
        return {
            "time": k * self.dt[i],
            "step": k,
            "depth": s[kernel.S_X + 2],
            "depth_ref": self.ref[i if self.ref.shape[0] > 1 else 0, k],
            "pitch": s[kernel.S_X + 4],
            "state": s[_X].copy(),
            "thrust": s[_THRUST] * self.gain(i),
            "current": s[_CURRENT].copy(),
            # a Python bool: SyncVectorEnv stores it as a bool array (a numpy bool would
            # become an object array there), as the batched env gives it
            "action_clipped": np.array(o[kernel.O_CLIPPED] != 0.0),  # 0-d: see env.py
            "termination_reason": np.int64(o[kernel.O_REASON]),
            "plant_factors": self.factors[i].copy(),
        }

    def info_rows(self, rows: np.ndarray | slice = _EVERY) -> dict[str, Any]:
        """The infos of the sub-envs ``rows`` (an index array, or a slice: every sub-env by
        default) as arrays over them (:data:`INFO_KEYS`; ``info_one``'s values stacked)."""
        # fancy indexing copies; a slice is copied once, so that no info shares memory
        # with the simulation (the keys below are views of that one fresh block)
        fresh = isinstance(rows, slice)
        s = self.sim[rows].copy() if fresh else self.sim[rows]
        k = self.k[rows].copy() if fresh else self.k[rows]
        if self.ref.shape[0] == 1:
            ref = self.ref[0, k]
        else:
            ref = self.ref[np.arange(self.n)[rows], k]
        g = self.plant_rows[rows, kernel.P_GAIN] if self.plant_rows.shape[0] > 1 else self.gain(0)
        out = self.out[rows]
        return {
            "time": k * self.dt[rows],
            "step": k,
            "depth": s[:, kernel.S_X + 2],
            "depth_ref": ref,
            "pitch": s[:, kernel.S_X + 4],
            "state": s[:, _X],
            "thrust": s[:, _THRUST] * (g[:, None] if np.ndim(g) else g),
            "current": s[:, _CURRENT],
            "action_clipped": out[:, kernel.O_CLIPPED] != 0.0,
            "termination_reason": out[:, kernel.O_REASON].astype(np.int64),
            "plant_factors": self.factors[rows].copy() if fresh else self.factors[rows],
        }

    def sim_state(self, i: int | None = None) -> SimState:
        """The true state of sub-env ``i``, or of all (``None``: fields over sub-envs)."""
        if i is None:
            info = self.info_rows()
            return SimState(
                state=info["state"],
                thrust=info["thrust"],
                command=self._commands(),
                current=info["current"],
                step=info["step"],
                time=info["time"],
            )
        k = self.k[i]
        return SimState(
            state=self.sim[i, _X],
            thrust=self.sim[i, _THRUST] * self.gain(i),
            command=self._commands()[i],
            current=self.sim[i, _CURRENT],
            step=k,
            time=k * self.dt[i],
        )

    def plant(self, i: int) -> VehicleParams:
        """The simulated plant of sub-env ``i`` in its current episode."""
        c = self.config
        if not c.randomize:
            return c.plant
        used = set(c.mismatch) | set(c.randomize)
        f = {key: float(v) for key, v in zip(MISMATCH_FIELDS, self.factors[i], strict=True)}
        return perturb(c.vehicle, {k: v for k, v in f.items() if k in used})
