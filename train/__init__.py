"""Reinforcement-learning training for rov-gym: the ``rov-train`` CLI and the agent format.

``rov_gym.train.agent_io.load_agent(path)`` loads a trained agent directory without
unpickling anything; ``rov_gym.train.training.run`` is the training loop behind ``rov-train``.
"""
