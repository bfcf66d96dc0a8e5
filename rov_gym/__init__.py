"""rov-gym: the PoseiBoT underwater vehicle as a Gymnasium environment.

Importing the package registers ``PoseiBoT-Depth-v0``::

    import gymnasium as gym
    import rov_gym  # noqa: F401

    env = gym.make("PoseiBoT-Depth-v0")
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from rov_gym.env import PoseiBoTDepthEnv
from rov_gym.errors import ParameterError
from rov_gym.sensors import SensorParams
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import DEFAULT_VEHICLE, VehicleParams

__all__ = [
    "DEFAULT_VEHICLE",
    "LSPB",
    "ParameterError",
    "PoseiBoTDepthEnv",
    "SensorParams",
    "VehicleParams",
]
__version__ = "0.1.0"

ENV_ID = "PoseiBoT-Depth-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="rov_gym.env:PoseiBoTDepthEnv",
        vector_entry_point="rov_gym.vector:PoseiBoTDepthVectorEnv",
    )
