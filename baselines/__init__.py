"""Classical agents for PoseiBoT-Depth-v0: PD, constrained MPC, penalty MPC and MPC+PD.

Every agent has stable-baselines3's ``predict(observation, state, episode_start,
deterministic) -> (action, state)``, a ``reset()`` and ``stats``; it reads the env's
configuration at construction and then acts on observations only::

    import gymnasium as gym
    import rov_gym  # noqa: F401
    from rov_gym.baselines import make_agent

    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("mpc-pd", env, solver="daqp")
"""

from __future__ import annotations

from typing import Any

from rov_gym.baselines.base import Agent, AgentStats

#: The names :func:`make_agent` knows.
AGENT_NAMES = ("pd", "mpc", "mpc-pd", "penalty-mpc", "pid", "mpc-kf", "mpc-offset-free")

__all__ = ["AGENT_NAMES", "Agent", "AgentStats", "make_agent"]


def make_agent(name: str, env: Any, **overrides: Any) -> Agent:
    """Build the classical agent ``name`` for ``env``; keyword overrides go to its constructor.

    Parameters
    ----------
    name:
        One of :data:`AGENT_NAMES`, or ``"mpc-sysid:DIR"``: ``mpc-kf`` with the model
        ``rov-sysid`` identified into ``DIR``.
    env:
        A PoseiBoT-Depth env (wrapped or not); its configuration is read now.
    **overrides:
        Constructor arguments, e.g. ``kp=60`` for ``"pd"``, ``solver="daqp"`` for the MPCs.

    Raises
    ------
    ValueError
        For an unknown ``name``.
    TypeError
        For an argument the agent does not take.
    """
    if name == "pd":
        from rov_gym.baselines.pd import PDAgent as cls
    elif name == "mpc":
        from rov_gym.baselines.mpc import MPCAgent as cls
    elif name == "mpc-pd":
        from rov_gym.baselines.mpc_pd import MPCPDAgent as cls
    elif name == "penalty-mpc":
        from rov_gym.baselines.penalty_mpc import PenaltyMPCAgent as cls
    elif name == "pid":
        from rov_gym.baselines.pid import PIDAgent as cls
    elif name == "mpc-kf":
        from rov_gym.baselines.offset_free import EstimatingMPCAgent as cls
    elif name == "mpc-offset-free":
        from rov_gym.baselines.offset_free import OffsetFreeMPCAgent as cls
    elif name.startswith("mpc-sysid:") and len(name) > len("mpc-sysid:"):
        from rov_gym.baselines.offset_free import EstimatingMPCAgent as cls

        if "model" in overrides:
            raise TypeError(f"agent {name!r} takes its model from its name; drop model=")
        overrides = {**overrides, "model": name[len("mpc-sysid:") :]}
    else:
        raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENT_NAMES)}, mpc-sysid:DIR")
    try:
        return cls(env, **overrides)
    except TypeError as exc:
        if "unexpected keyword" in str(exc):
            raise TypeError(f"unrecognized keywords for agent {name!r}: {exc}") from None
        raise
