"""Excited episodes for the identification: a stabilising PD plus designed forcing, logged.

``--excitation prbs`` or ``chirp`` (:data:`EXCITATIONS`) runs :class:`ExcitedPD` on the
scenario's plant and logs each episode in the format of :mod:`.logs`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.baselines.identified import SysIdError
from rov_gym.baselines.sysid.logs import log_meta

#: The ``--excitation`` choices: the leaderboard's logs as they are, or designed forcing.
EXCITATIONS = ("leaderboard-traces", "prbs", "chirp")


class ExcitedPD:
    """A stabilising PD (depth and pitch) plus a heave-force and pitch-moment excitation.

    ``prbs``: random steps (a random telegraph signal, the practical PRBS of system
    identification; Ljung, *System Identification*, 1999, sec. 13.3) of random level in
    ``[0.3, 1]`` times the amplitude, each held 0.5-3 s. ``chirp``: logarithmic sine sweeps,
    heave from 0.02 to 0.5 Hz and pitch from 0.5 down to 0.03 Hz over the episode.

    Parameters
    ----------
    env:
        The env.
    excitation:
        ``"prbs"`` or ``"chirp"``.
    seed:
        Seed of the random steps.
    heave_amplitude, pitch_amplitude:
        Heave force (N) and pitch moment (N m) amplitudes.
    kp, kd, pitch_kp, pitch_ki:
        The PD (stiffer than the paper's, so that the vehicle stays in the pool).
    """

    def __init__(self, env: Any, excitation: str, seed: int, heave_amplitude: float = 30.0,
                 pitch_amplitude: float = 2.0, kp: float = 60.0, kd: float = 180.0,
                 pitch_kp: float = 5.0, pitch_ki: float = 2.0) -> None:  # fmt: skip
        from rov_gym.baselines.linearize import pitch_allocation
        from rov_gym.baselines.pd import PDAgent

        if excitation not in ("prbs", "chirp"):
            raise SysIdError(f"excitation must be 'prbs' or 'chirp', got {excitation!r}")
        self.pd = PDAgent(env, kp=kp, kd=kd, pitch_kp=pitch_kp, pitch_ki=pitch_ki,
                          pitch_limit=10.0)  # fmt: skip
        self.config = self.pd.config
        self.excitation = excitation
        u = getattr(env, "unwrapped", env)
        n = int(u.config.n_steps)
        dt = self.config.control_period
        rng = np.random.default_rng(seed)
        t = dt * np.arange(n)
        if excitation == "prbs":
            self.heave = heave_amplitude * self._telegraph(rng, n, dt)
            self.moment = pitch_amplitude * self._telegraph(rng, n, dt)
        else:
            T = max(t[-1], dt)
            self.heave = heave_amplitude * np.sin(self._sweep_phase(t, T, 0.02, 0.5))
            self.moment = pitch_amplitude * np.sin(self._sweep_phase(t, T, 0.5, 0.03))
        self._heave_split = self.pd._heave
        self._pitch_split = np.zeros(4)
        self._pitch_split[[2, 3]] = pitch_allocation(self.config.vehicle)
        self.k = 0

    @staticmethod
    def _telegraph(rng: np.random.Generator, n: int, dt: float) -> np.ndarray:
        out = np.zeros(n)
        i = 0
        while i < n:
            hold = int(rng.uniform(0.5, 3.0) / dt) + 1
            out[i : i + hold] = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0)
            i += hold
        return out

    @staticmethod
    def _sweep_phase(t: np.ndarray, duration: float, f0: float, f1: float) -> np.ndarray:
        rate = math.log(f1 / f0) / duration
        return 2.0 * math.pi * f0 * (np.exp(rate * t) - 1.0) / rate

    def reset(self) -> None:
        self.pd.reset()
        self.k = 0

    def predict(self, obs: np.ndarray, *args: Any, **kwargs: Any) -> tuple[np.ndarray, None]:
        k = min(self.k, self.heave.size - 1)
        thrust = self.pd.thrust(np.asarray(obs, float))
        thrust = thrust + self._heave_split * self.heave[k] + self._pitch_split * self.moment[k]
        self.k += 1
        return self.config.action(thrust), None


#: The dive of the excitation episodes: deeper than the paper's, so that the excitation's
#: excursions stay in the pool; the scenario's plant and sensors are kept.
EXCITATION_DIVE = {"start_depth": 1.5, "end_depth": 3.5, "start_time": 5.0, "duration": 40.0,
                   "blend_time": 10.0}  # fmt: skip


def log_episodes(scenario: str, seeds: Sequence[int], excitation: str, folder: Path,
                 **env_overrides: Any) -> list[Path]:  # fmt: skip
    """Run and log one excited episode per seed of ``scenario`` into ``folder``.

    Each episode runs through :func:`rov_gym.rollout.run_episode` (``record="full"``) and
    is written by :func:`rov_gym.rollout.write_episode_log` as ``episode_<seed>.npz``.
    """
    from rov_gym.env import PoseiBoTDepthEnv
    from rov_gym.rollout import run_episode, write_episode_log
    from rov_gym.scenarios import get_scenario, merge_kwargs

    sc = get_scenario(scenario)
    kwargs = merge_kwargs(sc.env_kwargs, {"trajectory": EXCITATION_DIVE, **env_overrides})
    env = PoseiBoTDepthEnv(**kwargs)
    stored = json.loads(json.dumps(dict(kwargs)))
    extra = {**log_meta(env), "agent": f"pd+{excitation}", "scenario": scenario,
             "excitation": excitation}  # fmt: skip
    paths = []
    for seed in seeds:
        agent = ExcitedPD(env, excitation, seed=int(seed) + 7919)
        record = run_episode(agent, env, int(seed), record="full")
        paths.append(write_episode_log(folder / f"episode_{int(seed):04d}.npz", record, stored,
                                       extra))  # fmt: skip
    return paths
