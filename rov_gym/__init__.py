"""rov-gym: the PoseiBoT underwater vehicle as a Gymnasium environment.

Importing the package registers ``PoseiBoT-Depth-v0``::

    import gymnasium as gym
    import rov_gym  # noqa: F401

    env = gym.make("PoseiBoT-Depth-v0")
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from rov_gym.env import PoseiBoTDepthEnv
from rov_gym.errors import ParameterError, ResetNeeded
from rov_gym.sensors import SensorParams
from rov_gym.state import TERMINATION_REASONS, SimState
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import DEFAULT_VEHICLE, VehicleParams

__all__ = [
    "DEFAULT_VEHICLE",
    "LSPB",
    "ParameterError",
    "PoseiBoTDepthEnv",
    "ResetNeeded",
    "SensorParams",
    "SimState",
    "TERMINATION_REASONS",
    "VehicleParams",
]
__version__ = "0.2.0"

ENV_ID = "PoseiBoT-Depth-v0"

if ENV_ID not in registry:
    # No max_episode_steps here: the episode length follows episode_duration and
    # control_period (600 steps by default), which the registry cannot know before the
    # kwargs are given, and a fixed value would make gym.make add a TimeLimit cutting
    # every longer episode short. The entry point (rov_gym.env.make) wraps the env in a
    # TimeLimit of its own length that leaves env.spec.max_episode_steps None, as here;
    # the length is env.unwrapped.n_steps. The function carries the class's metadata,
    # which gym.make reads for render modes (render_mode="rgb_array_list" adds its
    # RenderCollection).
    register(
        id=ENV_ID,
        entry_point="rov_gym.env:make",
        vector_entry_point="rov_gym.vector:PoseiBoTDepthVectorEnv",
    )
