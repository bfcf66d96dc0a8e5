"""The stable-baselines3 VecEnv adapter of the batched env (rov_gym.sb3_vec)."""

from __future__ import annotations

import pytest

import rov_gym  # noqa: F401
from rov_gym.errors import ParameterError


def test_the_sb3_adapter_checks_its_arguments():
    pytest.importorskip("stable_baselines3")
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    with pytest.raises(ParameterError, match=r"num_envs must lie in \[1, 1000000\]"):
        PoseiBoTSB3VecEnv(0)
    with pytest.raises(ParameterError, match="full_info must be True or False"):
        PoseiBoTSB3VecEnv(2, full_info="no")
    with pytest.raises(ParameterError, match="substeps"):
        PoseiBoTSB3VecEnv(2, substeps=10**9)
