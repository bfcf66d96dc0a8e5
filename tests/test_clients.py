"""Short training runs of PoseiBoT-Depth-v0 in each major RL library.

These are the recipes of ``docs/clients.md``, run for a few thousand env steps with
50-step episodes (``episode_duration=5.0``). Each test asserts what a broken
integration gets wrong: the number of steps collected, finite losses, the observation
shape, and that the library's own episode bookkeeping saw truncations at step 50 (the
env's episode length), never elsewhere. Every test is slow; it is skipped when its client
is not installed, and fails instead in CI (``CI`` set; ``.ci/run`` installs the clients)::

    python -m pytest -q -m slow tests/test_clients.py

``python tests/test_clients.py [REPEAT [THREADS]]`` runs the same recipes REPEAT times
(default 3) with THREADS torch threads (default 1) and prints the training steps/s of
each (env steps over the wall time of the run, policy updates included): the figures
quoted in ``docs/clients.md``.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import require_client

import rov_gym  # noqa: F401  (registers PoseiBoT-Depth-v0)

pytestmark = pytest.mark.slow

ENV_ID = "PoseiBoT-Depth-v0"
EPISODE = {"episode_duration": 5.0}  # 50 control steps of 0.1 s
EPISODE_STEPS = 50
N_OBS = 33  # 10 instruments + 2 last actions + 21 reference points
REPO = Path(__file__).resolve().parents[1]


@dataclasses.dataclass
class Run:
    """What a short training run did, as the client itself recorded it."""

    client: str
    steps: int  # env steps collected
    seconds: float  # wall time of the run, updates included
    obs_shape: tuple[int, ...]  # one observation as the client handed it to the learner
    losses: list[float]  # the training losses the client reported
    truncated_lengths: list[int]  # lengths of the episodes that ended by truncation
    notes: dict = dataclasses.field(default_factory=dict)

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.seconds


def check(run: Run, steps: int) -> None:
    assert run.steps == steps
    assert run.obs_shape[-1] == N_OBS
    assert run.losses and all(math.isfinite(x) for x in run.losses), run.losses
    assert run.truncated_lengths, "no episode was truncated"
    assert set(run.truncated_lengths) == {EPISODE_STEPS}, sorted(set(run.truncated_lengths))


def truncated_lengths_from_flags(done: np.ndarray, truncated: np.ndarray) -> list[int]:
    """Lengths of the episodes seen whole in ``(T, N)`` done/truncated flags that ended
    truncated (the first episode of each column may have started before the record)."""
    lengths = []
    for j in range(done.shape[1]):
        ends = np.flatnonzero(done[:, j])
        for a, b in zip(ends[:-1], ends[1:]):
            if truncated[b, j]:
                lengths.append(int(b - a))
    return lengths


# ---------------------------------------------------------------------------- TorchRL
def torchrl_ppo(num_envs: int | None, frames: int = 2000, seed: int = 0) -> Run:
    """PPO in TorchRL; ``num_envs=None``: the single env, else the native batched env."""
    import torch
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.envs import GymEnv, GymWrapper, StepCounter, TransformedEnv
    from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss

    torch.manual_seed(seed)
    if num_envs is None:
        base = GymEnv(ENV_ID, **EPISODE)
    else:  # TorchRL wants "disabled" (its preferred mode) or "same_step" autoreset
        base = GymWrapper(
            gym.make_vec(ENV_ID, num_envs=num_envs, autoreset_mode="disabled", **EPISODE)
        )
    env = TransformedEnv(base, StepCounter())
    env.set_seed(seed)
    n_obs = env.observation_spec["observation"].shape[-1]
    n_act = env.action_spec.shape[-1]
    actor = ProbabilisticActor(
        TensorDictModule(
            nn.Sequential(
                MLP(in_features=n_obs, out_features=2 * n_act, num_cells=[64, 64]),
                NormalParamExtractor(),
            ),
            in_keys=["observation"],
            out_keys=["loc", "scale"],
        ),
        spec=env.action_spec,
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
    )
    critic = ValueOperator(
        MLP(in_features=n_obs, out_features=1, num_cells=[64, 64]), in_keys=["observation"]
    )
    loss_fn = ClipPPOLoss(actor, critic)
    loss_fn.make_value_estimator(gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss_fn.parameters(), lr=3e-4)
    collector = Collector(env, actor, frames_per_batch=500, total_frames=frames)

    steps, losses, lengths, obs_shape = 0, [], [], ()
    t0 = time.perf_counter()
    for batch in collector:
        steps += batch.numel()
        obs_shape = tuple(batch["observation"].shape)
        truncated = batch["next", "truncated"]
        lengths += batch["next", "step_count"][truncated].tolist()
        with torch.no_grad():
            loss_fn.value_estimator(batch)
        flat = batch.reshape(-1)
        for _ in range(2):
            for mb in flat[torch.randperm(len(flat))].split(250):
                out = loss_fn(mb)
                loss = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                optim.zero_grad()
                loss.backward()
                optim.step()
                losses.append(loss.item())
    seconds = time.perf_counter() - t0
    collector.shutdown()
    name = "torchrl, GymEnv" if num_envs is None else f"torchrl, native x{num_envs} disabled"
    return Run(name, steps, seconds, obs_shape, losses, lengths)


@pytest.mark.parametrize("num_envs", [None, 4], ids=["single", "native-disabled"])
def test_torchrl_ppo(num_envs):
    require_client("torchrl")
    check(torchrl_ppo(num_envs), 2000)


#: Every info key as TorchRL stores it (per env step): key -> (trailing shape, dtype name).
TORCHRL_INFO = {
    "time": ((), "float64"),
    "step": ((), "int64"),
    "depth": ((), "float64"),
    "depth_ref": ((), "float64"),
    "pitch": ((), "float64"),
    "state": ((12,), "float64"),
    "thrust": ((4,), "float64"),
    "current": ((3,), "float64"),
    "action_clipped": ((), "bool"),
    "termination_reason": ((), "int64"),
    "plant_factors": ((5,), "float64"),
}


def check_torchrl_info(td, batch: tuple[int, ...], done_infos: bool = True) -> None:
    """Every info key is in the rollout, with its dtype and shape; the termination codes
    and step counters agree with the done flags (``done_infos``: the info of a done step
    is that step's own, which TorchRL gives only in the same_step and disabled modes)."""
    nxt = td["next"]
    for key, (shape, dtype) in TORCHRL_INFO.items():
        value = nxt[key]
        assert tuple(value.shape) == (*batch, *shape), key
        assert str(value.dtype) == f"torch.{dtype}", key
    terminated = nxt["terminated"].squeeze(-1)
    truncated = nxt["truncated"].squeeze(-1)
    assert bool(terminated.any() or truncated.any())  # the rollout crossed an episode's end
    if not done_infos:
        return
    reason = nxt["termination_reason"]
    assert bool((reason[terminated] > 0).all()) and bool((reason[~terminated] == 0).all())
    assert bool((nxt["step"][truncated] == EPISODE_STEPS).all())
    assert bool((nxt["step"] <= EPISODE_STEPS).all())


def test_torchrl_same_step_native_env_reads_every_info_key():
    require_client("torchrl")
    from torchrl.envs import GymWrapper

    env = GymWrapper(gym.make_vec(ENV_ID, num_envs=2, autoreset_mode="same_step", **EPISODE))
    check_torchrl_info(env.rollout(120, break_when_any_done=False), (2, 120))


def test_torchrl_single_env_auto_registers_every_info_key():
    require_client("torchrl")
    from torchrl.envs import GymEnv

    env = GymEnv(ENV_ID, **EPISODE).auto_register_info_dict()
    check_torchrl_info(env.rollout(120, break_when_any_done=False), (120,))


def test_torchrl_gym_env_num_envs_reads_every_info_key():
    require_client("torchrl")
    from torchrl.envs import GymEnv

    # "rov_gym:" makes the spawned workers import rov_gym, which registers the id there.
    # Gymnasium's AsyncVectorEnv autoresets on the next step, and TorchRL then stores the
    # reset's info with the done step: the keys are all there, the done steps' values
    # are the new episode's (docs/clients.md: use the disabled or same_step mode)
    env = GymEnv(f"rov_gym:{ENV_ID}", num_envs=2, **EPISODE)
    try:
        td = env.rollout(120, break_when_any_done=False)
        check_torchrl_info(td, (2, 120), done_infos=False)
    finally:
        env.close()


def test_torchrl_gym_env_by_id_alone_single_and_vectorized():
    """``GymEnv(id)`` and ``GymEnv(id, num_envs=4)`` as a TorchRL user first writes them
    (TorchRL passes ``frameskip=1``; the env accepts it)."""
    require_client("torchrl")
    from torchrl.envs import GymEnv

    single = GymEnv(ENV_ID)
    assert tuple(single.rollout(5)["next", "observation"].shape) == (5, N_OBS)
    batched = GymEnv(f"rov_gym:{ENV_ID}", num_envs=4)
    try:
        td = batched.rollout(5)
        assert tuple(td["next", "observation"].shape) == (4, 5, N_OBS)
    finally:
        batched.close()


def test_torchrl_frame_skip_repeats_actions_in_its_own_wrapper():
    """``frame_skip=3``: the env refuses ``frameskip=3`` as TorchRL expects, and TorchRL
    then holds each action for three env steps itself."""
    require_client("torchrl")
    from torchrl.envs import GymEnv

    env = GymEnv(ENV_ID, frame_skip=3).auto_register_info_dict()
    assert env.wrapper_frame_skip == 3
    td = env.rollout(4, break_when_any_done=False)
    assert td["next", "step"].flatten().tolist() == [3, 6, 9, 12]


def test_torchrl_reads_info_keys_with_explicit_specs():
    """The documented way to get info keys into TorchRL's tensordicts (both envs)."""
    require_client("torchrl")
    import torch
    from torchrl.data import Unbounded
    from torchrl.envs import GymEnv, GymWrapper, default_info_dict_reader

    for env in (
        GymEnv(ENV_ID, **EPISODE),
        GymWrapper(gym.make_vec(ENV_ID, num_envs=3, autoreset_mode="disabled", **EPISODE)),
    ):
        keys = ["depth", "depth_ref", "step"]
        specs = [Unbounded(env.batch_size, dtype=torch.float64)] * 2
        specs.append(Unbounded(env.batch_size, dtype=torch.int64))
        env.set_info_dict_reader(default_info_dict_reader(keys, spec=specs))
        td = env.rollout(120, break_when_any_done=False)  # random actions
        nxt = td["next"]
        assert nxt["depth"].dtype == torch.float64 and nxt["step"].dtype == torch.int64
        assert bool(nxt["done"].any())  # episodes ended (mostly by leaving the pool)
        assert bool(((nxt["step"] >= 1) & (nxt["step"] <= EPISODE_STEPS)).all())
        assert set(nxt["step"][nxt["truncated"].squeeze(-1)].tolist()) <= {EPISODE_STEPS}


# --------------------------------------------------------------------------- Tianshou
def tianshou_ppo(num_envs: int | None, steps: int = 2000, seed: int = 0) -> Run:
    """PPO in Tianshou 2; ``num_envs=None``: the single env, else Tianshou's DummyVectorEnv
    (Tianshou resets its sub-envs itself; it takes env factories, not a Gymnasium VectorEnv)."""
    import torch
    from tianshou.algorithm import PPO
    from tianshou.algorithm.modelfree.reinforce import ProbabilisticActorPolicy
    from tianshou.algorithm.optim import AdamOptimizerFactory
    from tianshou.data import Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv
    from tianshou.trainer import OnPolicyTrainerParams
    from tianshou.utils.logger.logger_base import LazyLogger
    from tianshou.utils.net.common import Net
    from tianshou.utils.net.continuous import ContinuousActorProbabilistic, ContinuousCritic
    from torch.distributions import Independent, Normal

    class Losses(LazyLogger):  # keeps the mean loss of every update
        def __init__(self) -> None:
            super().__init__()
            self.losses: list[float] = []

        def log_update_data(self, log_data: dict, step: int) -> None:
            self.losses.append(float(log_data["loss"]["mean"]))

    torch.manual_seed(seed)
    env = gym.make(ENV_ID, **EPISODE)
    envs = (
        env
        if num_envs is None
        else DummyVectorEnv([lambda: gym.make(ENV_ID, **EPISODE)] * num_envs)
    )
    envs.reset(seed=seed)
    n_obs, space = env.observation_space.shape[0], env.action_space
    actor = ContinuousActorProbabilistic(
        preprocess_net=Net(state_shape=n_obs, hidden_sizes=[64, 64], activation=torch.nn.Tanh),
        action_shape=space.shape,
        unbounded=True,
    )
    critic = ContinuousCritic(
        preprocess_net=Net(state_shape=n_obs, hidden_sizes=[64, 64], activation=torch.nn.Tanh)
    )
    policy = ProbabilisticActorPolicy(
        actor=actor,
        dist_fn=lambda loc_scale: Independent(Normal(*loc_scale), 1),
        action_space=space,
        action_scaling=False,  # the action space already is [-1, 1]
        action_bound_method="clip",
    )
    algo = PPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=3e-4))
    buffer = VectorReplayBuffer(steps, num_envs or 1)
    collector = Collector(algo, envs, buffer, raise_on_nan_in_buffer=True)
    logger = Losses()
    seen: list[int] = []
    collect = collector.collect

    def collect_and_record(*args, **kwargs):  # the buffer holds one collection at a time
        stats = collect(*args, **kwargs)
        idx = buffer.sample_indices(0)
        seen.extend(buffer.info.step[idx][buffer.truncated[idx]].tolist())
        return stats

    collector.collect = collect_and_record
    t0 = time.perf_counter()
    stats = algo.run_training(
        OnPolicyTrainerParams(
            training_collector=collector,
            max_epochs=1,
            epoch_num_steps=steps,
            collection_step_num_env_steps=500,
            update_step_num_repetitions=2,
            batch_size=250,
            test_in_training=False,
            logger=logger,
            show_progress=False,
            verbose=False,
        )
    )
    seconds = time.perf_counter() - t0
    name = "tianshou, single env" if num_envs is None else f"tianshou, DummyVectorEnv x{num_envs}"
    return Run(name, stats.train_step, seconds, buffer.obs.shape[1:], logger.losses, seen)


@pytest.mark.parametrize("num_envs", [None, 4], ids=["single", "dummy-vector"])
def test_tianshou_ppo(num_envs):
    require_client("tianshou")
    check(tianshou_ppo(num_envs), 2000)


# ------------------------------------------------------------------------------- skrl
def skrl_ppo(num_envs: int | None, steps: int = 2000, autoreset_mode: str = "same_step") -> Run:
    """PPO in skrl; ``num_envs=None``: the single env, else the native batched env."""
    import tempfile

    import torch
    from skrl.agents.torch.ppo import PPO, PPO_CFG
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.memories.torch import RandomMemory
    from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
    from skrl.trainers.torch import SequentialTrainer, SequentialTrainerCfg
    from skrl.utils import set_seed
    from torch import nn

    class Policy(GaussianMixin, Model):
        def __init__(self, observation_space, action_space, device):
            Model.__init__(
                self, observation_space=observation_space, action_space=action_space, device=device
            )
            GaussianMixin.__init__(self, clip_actions=True)
            self.net = nn.Sequential(
                nn.Linear(self.num_observations, 64), nn.Tanh(), nn.Linear(64, self.num_actions)
            )
            self.log_std = nn.Parameter(torch.zeros(self.num_actions))

        def compute(self, inputs, role=""):
            return self.net(inputs["observations"]), {"log_std": self.log_std}

    class Value(DeterministicMixin, Model):
        def __init__(self, observation_space, action_space, device):
            Model.__init__(
                self, observation_space=observation_space, action_space=action_space, device=device
            )
            DeterministicMixin.__init__(self)
            self.net = nn.Sequential(
                nn.Linear(self.num_observations, 64), nn.Tanh(), nn.Linear(64, 1)
            )

        def compute(self, inputs, role=""):
            return self.net(inputs["observations"]), {}

    set_seed(0)
    if num_envs is None:
        env = wrap_env(gym.make(ENV_ID, **EPISODE))
    else:  # skrl expects a vector env that resets within the step: "same_step"
        env = wrap_env(
            gym.make_vec(ENV_ID, num_envs=num_envs, autoreset_mode=autoreset_mode, **EPISODE)
        )
    rollouts = 128
    models = {
        "policy": Policy(env.observation_space, env.action_space, env.device),
        "value": Value(env.observation_space, env.action_space, env.device),
    }
    memory = RandomMemory(memory_size=rollouts, num_envs=env.num_envs, device=env.device)
    cfg = PPO_CFG(rollouts=rollouts, learning_epochs=2, mini_batches=2, learning_rate=3e-4)
    cfg.experiment.directory = tempfile.mkdtemp(prefix="skrl-")
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    agent = PPO(
        models=models,
        memory=memory,
        observation_space=env.observation_space,
        action_space=env.action_space,
        device=env.device,
        cfg=cfg,
    )
    losses: list[float] = []
    track = agent.track_data

    def track_data(tag, value):
        if tag.startswith("Loss /"):
            losses.append(float(value))
        track(tag, value)

    agent.track_data = track_data

    # record each transition the agent stores (skrl's memory is overwritten every rollout)
    rewards, done, truncated, obs_shape = [], [], [], ()
    record = agent.record_transition

    def record_transition(**kw):
        nonlocal obs_shape
        obs_shape = tuple(kw["observations"].shape)
        rewards.append(kw["rewards"].flatten().numpy().copy())
        done.append((kw["terminated"] | kw["truncated"]).flatten().numpy().copy())
        truncated.append(kw["truncated"].flatten().numpy().copy())
        record(**kw)

    agent.record_transition = record_transition
    timesteps = steps // env.num_envs
    # headless left at its default (False): the trainer calls env.render() every step,
    # which goes through the vector env's call("render")
    trainer = SequentialTrainer(
        env=env,
        agents=agent,
        cfg=SequentialTrainerCfg(
            timesteps=timesteps, disable_progressbar=True, close_environment_at_exit=False
        ),
    )
    t0 = time.perf_counter()
    trainer.train()
    seconds = time.perf_counter() - t0
    env.close()
    return Run(
        "skrl, single env" if num_envs is None else f"skrl, native x{num_envs} {autoreset_mode}",
        timesteps * env.num_envs,
        seconds,
        obs_shape,
        losses,
        truncated_lengths_from_flags(np.array(done), np.array(truncated)),
        {"zero_reward_rows": int((np.array(rewards) == 0.0).sum())},
    )


@pytest.mark.filterwarnings("ignore:.*render\\(\\) called without a render_mode")
@pytest.mark.parametrize("num_envs", [None, 4], ids=["single", "native-same-step"])
def test_skrl_ppo(num_envs):
    require_client("skrl")
    run = skrl_ppo(num_envs)
    check(run, 2000)
    assert run.notes["zero_reward_rows"] == 0  # no transition of an ignored action was stored


@pytest.mark.filterwarnings("ignore:.*render\\(\\) called without a render_mode")
def test_skrl_next_step_stores_the_ignored_reset_steps():
    """Why docs/clients.md asks skrl users for same_step: in next_step mode the step after an
    episode's end is the reset (action ignored, reward 0), which skrl stores as a transition."""
    require_client("skrl")
    run = skrl_ppo(4, autoreset_mode="next_step")
    assert run.notes["zero_reward_rows"] > 0
    assert set(run.truncated_lengths) == {EPISODE_STEPS + 1}  # the reset step counted in


# ------------------------------------------------------------------- CleanRL-style PPO
def cleanrl_ppo(
    vectorization_mode: str = "vector_entry_point",
    num_envs: int = 4,
    steps: int = 2048,
    rollout: int = 128,
    seed: int = 0,
) -> Run:
    """A CleanRL-style PPO: plain torch over ``gym.make_vec`` in same_step autoreset,
    bootstrapping truncated episodes from ``info["final_obs"]``."""
    import torch
    from torch import nn
    from torch.distributions import Normal

    torch.manual_seed(seed)
    if vectorization_mode == "sync":  # N single envs (gym.make) in a SyncVectorEnv
        envs = gym.make_vec(
            ENV_ID,
            num_envs=num_envs,
            vectorization_mode="sync",
            vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP},
            **EPISODE,
        )
    else:  # the native batched env
        envs = gym.make_vec(ENV_ID, num_envs=num_envs, autoreset_mode="same_step", **EPISODE)
    n_obs = envs.single_observation_space.shape[0]
    n_act = envs.single_action_space.shape[0]
    pi = nn.Sequential(nn.Linear(n_obs, 64), nn.Tanh(), nn.Linear(64, n_act))
    vf = nn.Sequential(nn.Linear(n_obs, 64), nn.Tanh(), nn.Linear(64, 1))
    log_std = nn.Parameter(torch.full((n_act,), -0.5))
    optim = torch.optim.Adam([*pi.parameters(), *vf.parameters(), log_std], lr=3e-4)
    gamma, lam = 0.99, 0.95

    obs, _ = envs.reset(seed=seed)
    losses, lengths, done_steps = [], [], 0
    t0 = time.perf_counter()
    for _ in range(steps // (num_envs * rollout)):
        b_obs, b_act, b_logp, b_rew, b_done, b_val = [], [], [], [], [], []
        for _ in range(rollout):
            o = torch.as_tensor(obs)
            with torch.no_grad():
                dist = Normal(pi(o), log_std.exp())
                act = dist.sample()
                b_logp.append(dist.log_prob(act).sum(-1))
                b_val.append(vf(o).squeeze(-1))
            obs, reward, terminated, truncated, info = envs.step(act.clamp(-1, 1).numpy())
            reward = reward.astype(np.float32)
            if truncated.any():  # bootstrap from the true last observation of the episode
                final = np.stack(info["final_obs"][truncated]).astype(np.float32)
                with torch.no_grad():
                    reward[truncated] += gamma * vf(torch.as_tensor(final)).squeeze(-1).numpy()
                lengths += info["final_info"]["step"][truncated].tolist()
            done_steps += num_envs
            b_obs.append(o)
            b_act.append(act)
            b_rew.append(torch.as_tensor(reward))
            b_done.append(torch.as_tensor(terminated | truncated, dtype=torch.float32))
        with torch.no_grad():
            next_val = vf(torch.as_tensor(obs)).squeeze(-1)
        adv, gae = torch.zeros(rollout, num_envs), torch.zeros(num_envs)
        for t in reversed(range(rollout)):
            nv = next_val if t == rollout - 1 else b_val[t + 1]
            delta = b_rew[t] + gamma * nv * (1 - b_done[t]) - b_val[t]
            gae = delta + gamma * lam * (1 - b_done[t]) * gae
            adv[t] = gae
        ret = adv + torch.stack(b_val)
        flat = [torch.stack(x).flatten(0, 1) for x in (b_obs, b_act, b_logp)]
        f_obs, f_act, f_logp = flat
        f_adv, f_ret = adv.flatten(), ret.flatten()
        for _ in range(2):
            for idx in torch.randperm(len(f_obs)).split(256):
                dist = Normal(pi(f_obs[idx]), log_std.exp())
                ratio = (dist.log_prob(f_act[idx]).sum(-1) - f_logp[idx]).exp()
                a = (f_adv[idx] - f_adv[idx].mean()) / (f_adv[idx].std() + 1e-8)
                pg = -torch.min(ratio * a, ratio.clamp(0.8, 1.2) * a).mean()
                v_loss = 0.5 * ((vf(f_obs[idx]).squeeze(-1) - f_ret[idx]) ** 2).mean()
                loss = pg + 0.5 * v_loss
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_([*pi.parameters(), *vf.parameters()], 0.5)
                optim.step()
                losses.append(loss.item())
    seconds = time.perf_counter() - t0
    envs.close()
    mode = "native" if vectorization_mode != "sync" else "SyncVectorEnv"
    return Run(
        f"cleanrl-style, {mode} x{num_envs} same_step",
        done_steps,
        seconds,
        tuple(obs.shape),
        losses,
        lengths,
    )


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"], ids=["native", "sync"])
def test_cleanrl_style_ppo(mode):
    require_client("torch")
    run = cleanrl_ppo(mode)
    check(run, 2048)
    assert run.obs_shape == (4, N_OBS)


# ---------------------------------------------------------------- stable-baselines3
def sb3_ppo(adapter: bool, steps: int = 2048, algo: str = "ppo") -> Run:
    """PPO in SB3 on ``PoseiBoTSB3VecEnv`` (the batched env) or ``DummyVecEnv`` (N single
    envs); ``algo="recurrent-ppo"``: sb3-contrib's RecurrentPPO."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    if adapter:
        from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

        env = VecMonitor(PoseiBoTSB3VecEnv(4, **EPISODE))
    else:  # DummyVecEnv of Monitor(gym.make(...))
        env = make_vec_env(ENV_ID, n_envs=4, seed=0, env_kwargs=EPISODE)

    class Episodes(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.lengths: list[int] = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info and info["TimeLimit.truncated"]:
                    self.lengths.append(int(info["episode"]["l"]))
            return True

    if algo == "ppo":
        model = PPO("MlpPolicy", env, n_steps=256, batch_size=256, n_epochs=2, seed=0)
    else:
        from sb3_contrib import RecurrentPPO

        model = RecurrentPPO("MlpLstmPolicy", env, n_steps=128, batch_size=256, n_epochs=2, seed=0)
    episodes = Episodes()
    t0 = time.perf_counter()
    model.learn(steps, callback=episodes)
    seconds = time.perf_counter() - t0
    values = model.logger.name_to_value  # the last update's, not dumped yet
    losses = [
        float(values[k]) for k in ("train/loss", "train/value_loss", "train/policy_gradient_loss")
    ]
    name = f"{'sb3' if algo == 'ppo' else 'sb3-contrib RecurrentPPO'}, "
    name += "PoseiBoTSB3VecEnv x4" if adapter else "DummyVecEnv x4"
    env.close()
    return Run(
        name, model.num_timesteps, seconds, model.observation_space.shape, losses, episodes.lengths
    )


@pytest.mark.parametrize("adapter", [True, False], ids=["PoseiBoTSB3VecEnv", "DummyVecEnv"])
def test_sb3_ppo(adapter):
    require_client("stable_baselines3")
    check(sb3_ppo(adapter), 2048)


def test_sb3_contrib_recurrent_ppo():
    require_client("sb3_contrib")
    check(sb3_ppo(True, steps=1024, algo="recurrent-ppo"), 1024)


# ----------------------------------------------------------------------------- RL Zoo
def zoo_rollout(conf: Path, n_envs: int | None = None) -> tuple[int, int]:
    """``n_envs`` and the env steps of one PPO rollout (``n_envs * n_steps``) in a Zoo file."""
    import yaml

    hyper = yaml.safe_load(conf.read_text())[ENV_ID]
    n_envs = int(hyper["n_envs"]) if n_envs is None else n_envs
    return n_envs, n_envs * int(hyper["n_steps"])


def zoo_ppo(
    out: Path, conf: str = "train/ppo.yaml", n_envs: int | None = 8, threads: int = -1
) -> Run:
    """``python -m rl_zoo3.train --algo ppo --env PoseiBoT-Depth-v0 --gym-packages rov_gym
    --conf-file train/ppo.yaml`` (a DummyVecEnv of single envs in VecNormalize) for two
    rollouts (one update logged) of 50-step episodes, on ``n_envs`` envs instead of the
    file's to keep it short (``None``: the file's; its 64 x 256-step rollouts took 34 s
    here); the steps/s are SB3's ``time/fps`` at the last log."""
    n_envs, rollout = zoo_rollout(REPO / conf, n_envs)
    steps = 2 * rollout
    args = (
        f"--algo ppo --env {ENV_ID} --gym-packages rov_gym --conf-file {conf} -n {steps} "
        f"--seed 0 --eval-freq -1 --log-interval 1 -f {out} "
        f"--env-kwargs episode_duration:{EPISODE['episode_duration']} "
        f"--hyperparams n_envs:{n_envs} --num-threads {threads}"
    )
    cmd = [sys.executable, "-m", "rl_zoo3.train", *args.split()]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    run_dir = out / "ppo" / f"{ENV_ID}_1"
    assert (run_dir / f"{ENV_ID}.zip").is_file()
    lengths = []  # every episode of the 8 Monitor files
    for path in sorted(run_dir.glob("*.monitor.csv")):
        with path.open() as f:
            next(f)  # the '#{"t_start": ...}' line
            lengths += [int(row["l"]) for row in csv.DictReader(f)]
    assert 0 < sum(lengths) <= steps
    assert max(lengths) == EPISODE_STEPS  # no episode ran past the env's episode length
    losses = [float(x) for x in re.findall(r"\|\s+value_loss\s+\|\s+(\S+)", proc.stdout)]
    fps = [int(x) for x in re.findall(r"\|\s+fps\s+\|\s+(\d+)", proc.stdout)]
    truncated = [n for n in lengths if n == EPISODE_STEPS]
    return Run(
        f"rl_zoo3 ({Path(conf).name}), DummyVecEnv x{n_envs}",
        steps,
        steps / fps[-1],
        (N_OBS,),
        losses,
        truncated,
        {"stdout": proc.stdout},
    )


def test_rl_zoo_trains_with_the_shipped_conf_file(tmp_path):
    require_client("rl_zoo3")
    run = zoo_ppo(tmp_path)
    # the file's normalize string (the line docs/clients.md gives Zoo users), read by the
    # Zoo as VecNormalize's keyword arguments, and its transforms, imported by the Zoo
    out = run.notes["stdout"]
    assert "Normalization activated: {'norm_obs': True, 'norm_reward': False, 'gamma': 0.99}" in out
    for name in ("TrimAction", "RelativeObservation", "DiscountedTermination", "RewardScale"):
        assert f"rov_gym.wrappers.{name}Wrapper" in out
    assert (tmp_path / "ppo" / f"{ENV_ID}_1" / ENV_ID / "vecnormalize.pkl").is_file()
    check(run, 2 * zoo_rollout(REPO / "train" / "ppo.yaml", 8)[1])


# ------------------------------------------------------------------ steps/s, by hand
def main(repeat: int = 3, threads: int = 1) -> None:
    """Run every recipe ``repeat`` times with ``threads`` torch threads and print its
    training steps/s (median and range): the figures of docs/clients.md."""
    import importlib.util
    import statistics
    import tempfile
    import warnings

    import torch

    torch.set_num_threads(threads)

    def have(module: str) -> bool:
        return importlib.util.find_spec(module) is not None

    recipes = []
    if have("torchrl"):
        recipes += [lambda: torchrl_ppo(None), lambda: torchrl_ppo(4)]
    if have("tianshou"):
        recipes += [lambda: tianshou_ppo(None), lambda: tianshou_ppo(4)]
    if have("skrl"):
        recipes += [lambda: skrl_ppo(None), lambda: skrl_ppo(4)]
    recipes += [lambda: cleanrl_ppo("vector_entry_point"), lambda: cleanrl_ppo("sync")]
    if have("stable_baselines3"):
        recipes += [lambda: sb3_ppo(True), lambda: sb3_ppo(False)]
    if have("rl_zoo3"):
        recipes.append(lambda: zoo_ppo(Path(tempfile.mkdtemp(prefix="zoo-")), threads=threads))
    warnings.simplefilter("ignore")
    head = f"steps/s (median, min-max of {repeat})"
    print(f"{'recipe':<45} {'env steps':>9} {head:>32}  ({threads} torch thread(s))")
    for recipe in recipes:
        runs = [recipe() for _ in range(repeat)]
        rates = sorted(r.steps_per_s for r in runs)
        spread = f"{statistics.median(rates):.0f} ({rates[0]:.0f}-{rates[-1]:.0f})"
        print(f"{runs[0].client:<45} {runs[0].steps:>9} {spread:>32}", flush=True)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
