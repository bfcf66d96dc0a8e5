"""Reinforcement-learning training for rov-gym: the ``rov-train`` CLI and the agent format.

``rov_gym.train.agent_io.load_agent(path)`` loads a trained agent directory without
unpickling anything; ``rov_gym.train.training.run`` is the training loop behind ``rov-train``.
"""

# ResidualAction joins the transforms that configs and agent directories may name
from rov_gym.train import residual as _residual  # noqa: E402, F401
