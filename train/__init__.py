"""Reinforcement-learning training for rov-gym: the ``rov-train`` CLI and the agent format.

``train.agent_io.load_agent(path)`` loads a trained agent directory without
unpickling anything; ``train.training.run`` is the training loop behind ``rov-train``.
"""
