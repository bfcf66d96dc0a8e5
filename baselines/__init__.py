"""Classical agents for PoseiBoT-Depth-v0: PD, PID, LQ, constrained MPC, penalty MPC and MPC+PD.

Every agent has stable-baselines3's ``predict(observation, state, episode_start,
deterministic) -> (action, state)``, a ``reset()`` and ``stats``; it reads the env's
configuration at construction and then acts on observations only::

    import gymnasium as gym
    import rov_gym  # noqa: F401
    from rov_gym.baselines import make_agent

    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("mpc-pd", env, solver="daqp")

The names live in a registry (:mod:`rov_gym.baselines.registry`): ``register(name,
factory)`` adds one, ``make_agent`` builds any registered name.
"""

from __future__ import annotations

from rov_gym.baselines.base import Agent, AgentStats
from rov_gym.baselines.registry import (
    AGENT_NAMES,
    OPT_IN_NAMES,
    UnknownClassicalAgentError,
    make_agent,
    register,
    registered_names,
)

__all__ = [
    "AGENT_NAMES",
    "OPT_IN_NAMES",
    "Agent",
    "AgentStats",
    "UnknownClassicalAgentError",
    "make_agent",
    "register",
    "registered_names",
]
