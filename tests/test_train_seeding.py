"""Independent training runs: sub-env seeds from SeedSequence, apart from every evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from rov_gym.train.seeding import (
    EVALUATION_SEED_RANGES,
    SeedRangeError,
    check_training_seeds,
    subenv_seeds,
)


def test_subenv_seeds_are_seedsequence_children():
    seeds = subenv_seeds(7, 4)
    expected = [int(c.generate_state(1, np.uint64)[0]) >> 1
                for c in np.random.SeedSequence(7).spawn(4)]  # fmt: skip
    assert seeds == expected and len(set(seeds)) == 4
    assert all(0 <= s < 2**63 for s in seeds)  # what the envs' reset(seed=) accepts
    assert subenv_seeds(7, 2) == seeds[:2]  # more sub-envs do not move the first ones
    # the old convention (seed + i) shared all but one sub-env between runs k and k+1
    assert not set(subenv_seeds(8, 4)) & set(seeds)


def test_runs_k_and_k_plus_1_draw_different_dives_and_plants():
    pytest.importorskip("stable_baselines3")
    from rov_gym.scenarios import get_scenario, merge_kwargs
    from rov_gym.train.envs import make_vec_env
    from rov_gym.train.training import TrainConfig

    kwargs = merge_kwargs(get_scenario("randomized").env_kwargs,
                          get_scenario("random-dive").env_kwargs)  # fmt: skip

    def first_episodes(seed: int) -> tuple[np.ndarray, np.ndarray]:
        config = TrainConfig(algo="ppo", env_id="PoseiBoT-Depth-v0", seed=seed, timesteps=1,
                             out=None, env_kwargs=kwargs, hyperparams={"n_envs": 8})  # fmt: skip
        vec = make_vec_env(config, 8)
        obs = vec.reset()
        factors = np.array([info["plant_factors"] for info in vec.venv.reset_infos])
        vec.close()
        return obs, factors

    obs0, plants0 = first_episodes(0)
    obs0_again, _ = first_episodes(0)
    obs1, plants1 = first_episodes(1)
    np.testing.assert_array_equal(obs0, obs0_again)  # same seed, same episodes
    # under seed + i, sub-env i of run 1 replayed sub-env i + 1 of run 0: no longer
    for i in range(7):
        assert not np.array_equal(obs1[i], obs0[i + 1])
        assert not np.array_equal(plants1[i], plants0[i + 1])
    assert not any(np.array_equal(a, b) for a in obs1 for b in obs0)


def test_a_training_seed_in_an_evaluation_range_is_refused_in_one_line():
    seeds = subenv_seeds(3, 2)
    ranges = {"the leaderboard's seeds": (seeds[1] - 1, seeds[1] + 1)}
    with pytest.raises(SeedRangeError) as err:
        check_training_seeds(3, 2, ranges)
    message = str(err.value)
    assert "\n" not in message and "sub-env 1" in message and "choose another --seed" in message
    assert check_training_seeds(3, 2) == seeds  # apart from the real ranges
    assert EVALUATION_SEED_RANGES  # the ranges the default check uses
    for lo, hi in EVALUATION_SEED_RANGES.values():
        assert not any(lo <= s <= hi for k in range(50) for s in subenv_seeds(k, 64))


def test_rov_train_checks_the_training_seeds_at_start_up(monkeypatch, tmp_path, capsys):
    from rov_gym.train import seeding
    from rov_gym.train.cli import main

    bad = subenv_seeds(0, 1)[0]
    monkeypatch.setattr(seeding, "EVALUATION_SEED_RANGES", {"a test range": (bad, bad)})
    status = main(["--algo", "ppo", "--seed", "0", "--out", str(tmp_path / "r"),
                   "--hyperparams", "n_envs=1"])  # fmt: skip
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"seeded with {bad}, one of a test range" in err
    assert not (tmp_path / "r").exists()  # refused before anything was written


@pytest.mark.parametrize("seed", [-1, 2**32, 1.5, True])
def test_run_seeds_out_of_range_are_refused(seed):
    with pytest.raises(SeedRangeError, match="seed must be an integer in"):
        subenv_seeds(seed, 2)
