"""A PD depth controller with reference feed-forward: the worked example of docs/controllers.md.

Score it (tests/test_controllers_doc.py does, on ``paper``)::

    rov-leaderboard --agents pd,docs/examples/pd_feedforward.py:PDFeedForward --scenarios paper

Heave force about the hover trim ``Z_0`` (N), with the reference's rate and acceleration
from the preview (finite differences), ``m_z = m - Z_wdot`` the heave mass with added mass:

    Z = Z_0 + m_z * zref_ddot + kp * (zref - z) + kd * (zref_dot - z_dot)

and a PD pitch moment ``M = -kp_pitch * theta - kd_pitch * q`` (N m) that holds the nose
level; ``[Z, M]`` is split over T3 and T4 through the heave and pitch rows of the thrust
map, then divided by the thrust limit into actions in [-1, 1].
"""

from __future__ import annotations

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.base import EnvConfig
from rov_gym.dynamics import hover_trim


class PDFeedForward:
    """PD on depth with the reference's acceleration fed forward; PD on pitch."""

    def __init__(self, env, kp=200.0, kd=200.0, kp_pitch=40.0, kd_pitch=20.0):
        cfg = EnvConfig.from_env(env)  # configuration only, read once
        veh = cfg.vehicle
        self.dt, self.limit, self.n_act = cfg.control_period, cfg.thrust_limit, cfg.n_act
        self.kp, self.kd, self.kp_pitch, self.kd_pitch = kp, kd, kp_pitch, kd_pitch
        self.m_z = veh.mass - veh.added_mass[2]  # Z_wdot < 0: added mass
        self.trim = hover_trim(veh)[2:]  # T3, T4 (N) that hold the level vehicle at rest
        lmap = np.asarray(veh.thrust_map)[[2, 4]][:, 2:]  # heave Z and pitch M rows, T3 T4
        self.alloc = np.linalg.inv(lmap)  # [T3, T4] = alloc @ [Z, M]
        self.cols = list(cfg.active).index(2), list(cfg.active).index(3)

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        ref = obs[O.preview(self.n_act)]
        r0, r1, r2 = ref[0], ref[min(1, ref.size - 1)], ref[min(2, ref.size - 1)]
        ref_dot = (r1 - r0) / self.dt
        ref_ddot = (r2 - 2 * r1 + r0) / self.dt**2
        theta = obs[O.PITCH]
        z_dot = -np.sin(theta) * obs[O.U] + np.cos(theta) * obs[O.W]  # earth-frame rate
        heave = self.m_z * ref_ddot + self.kp * (r0 - obs[O.DEPTH]) + self.kd * (ref_dot - z_dot)
        moment = -self.kp_pitch * theta - self.kd_pitch * obs[O.Q]
        thrust = self.trim + self.alloc @ np.array([heave, moment])
        action = np.zeros(self.n_act, np.float32)
        action[list(self.cols)] = np.clip(thrust / self.limit, -1.0, 1.0)
        return action, state
