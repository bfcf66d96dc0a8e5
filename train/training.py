"""Training runs: build the vectorized env and the SB3 model, evaluate, checkpoint, save agents.

A run writes into its output folder::

    OUT/
      config.json            what was asked for (algo, env, kwargs, hyperparameters, seed, timesteps)
      best/                  agent directory of the best evaluation so far (rov_gym.train.agent_io)
      final/                 agent directory at the end of the run
      checkpoints/step_<n>/  resumable training state, plain data only (see save_checkpoint)
      checkpoints/latest.json
      evaluations.json       every periodic evaluation on the held-out seeds
      learning_curve.png     the evaluations plotted (rov_gym.train.plotting)
      tb/                    TensorBoard logs

Checkpoints hold the full policy weights (safetensors), the optimizer states (a torch
file read back with ``weights_only=True``), the replay buffer of SAC and TD3 (``.npz``
read with ``allow_pickle=False``), the VecNormalize statistics and the step counter
(JSON), so that resuming never unpickles anything either. That is why the run does not
use stable-baselines3's ``CheckpointCallback`` (``model.save``, ``save_replay_buffer``
and ``save_vecnormalize`` write cloudpickle files, which a checkpoint folder shared like
an agent would make a code-execution channel) nor its ``EvalCallback`` (which scores
the wrapped training env with SB3's return; the evaluations here are the leaderboard's
own, on the unwrapped scenario env, through the agent's saved transforms). Only public
attributes of SB3's models and buffers are read and written: the resumed run's step
count continues, while SB3's logging counters (updates, episodes) start again.

The training env is the project's batched env (:class:`rov_gym.sb3_vec.PoseiBoTSB3VecEnv`,
``n_envs`` vehicles stepped at once by the compiled kernel) for PoseiBoT-Depth-v0, and
``DummyVecEnv`` for any other registered id; the learner sees it through the transforms
of the hyperparameters' ``env_wrapper`` (:mod:`rov_gym.wrappers`), which the agent
directory records.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rov_gym.train import hyperparams as hpmod
from rov_gym.train.agent_io import atomic_write_bytes, atomic_write_json, save_agent

#: Seeds of the periodic evaluations: apart from the leaderboard's seeds (0-9) and the
#: test seeds of ``rov_gym.train.compare`` (1000-1009).
EVAL_SEEDS = (900, 901, 902, 903, 904)
#: The evaluation seeds a run may use: 900-999, so that the agent kept as ``best`` is never
#: chosen on the seeds it is scored on.
EVAL_SEED_RANGE = (900, 999)
#: The largest step counts (``timesteps``, ``eval_freq``, ``checkpoint_freq``) and torch threads.
MAX_TIMESTEPS = 10**12
MAX_THREADS = 1024


class TrainingError(ValueError):
    """A training run cannot start with the settings given."""


@dataclass
class TrainConfig:
    """Everything a training run needs; ``hyperparams`` are merged and validated already."""

    algo: str
    env_id: str
    seed: int
    timesteps: int
    out: Path
    env_kwargs: dict = field(default_factory=dict)
    hyperparams: dict = field(default_factory=dict)
    eval_freq: int = 10_000
    eval_seeds: tuple = EVAL_SEEDS
    checkpoint_freq: int = 50_000
    progress_bar: bool = True
    tensorboard: bool = True
    plot: bool = True
    n_threads: int = 1
    device: str = "cpu"
    verbose: int = 0
    #: ``"sb3"`` (stable-baselines3, torch) or ``"sbx"`` (sbx-rl, JAX; SAC and TD3)
    impl: str = "sb3"
    #: the scenario of rov_gym.scenarios the env kwargs came from (recorded with the agents)
    scenario: str | None = None

    def to_json(self) -> dict:
        d = asdict(self)
        d["out"] = str(self.out)
        d["eval_seeds"] = list(self.eval_seeds)
        return d

    @property
    def wrappers(self) -> list:
        """The learner's transforms (``env_wrapper`` of the hyperparameters), as specs;
        ``DiscountedTermination`` discounts with the algorithm's ``gamma`` unless it names one."""
        from rov_gym.wrappers import with_gamma

        specs = list(self.hyperparams.get("env_wrapper") or [])
        return with_gamma(specs, float(self.hyperparams.get("gamma", 0.99)))

    def task_config(self) -> Any:
        """The env's validated configuration (for the transforms' parameters)."""
        import rov_gym  # noqa: F401

        env = gym.make(self.env_id, **self.env_kwargs)
        try:
            return getattr(env.unwrapped, "config", None)
        finally:
            env.close()


# ----------------------------------------------------------------------- evaluation
class _PredictAgent:
    """A ``predict(obs) -> action`` function in the agent shape the rollout layer runs."""

    def __init__(self, predict: Callable[[np.ndarray], np.ndarray],
                 reset: Callable[[], None] | None) -> None:  # fmt: skip
        self._predict, self._reset = predict, reset

    def reset(self) -> None:
        if self._reset is not None:
            self._reset()

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        return self._predict(obs), state


#: The figures of an evaluation, averaged over its episodes (rov_gym.metrics' names).
EVAL_FIGURES = ("cost", "mse_z", "mse_pitch", "rms_t3", "rms_t4", "rms_trim", "return")


def evaluate(
    predict: Callable[[np.ndarray], np.ndarray],
    env_id: str,
    env_kwargs: Mapping[str, Any],
    seeds: Sequence[int],
    reset: Callable[[], None] | None = None,
) -> dict:
    """Run one deterministic episode per seed and return the leaderboard's figures.

    Parameters
    ----------
    predict
        Maps one raw observation to one action.
    env_id, env_kwargs
        The environment to build with ``gym.make``.
    seeds
        One episode per seed (``env.reset(seed=s)``).
    reset
        Called at the start of every episode (an agent's ``reset``).

    Returns
    -------
    dict
        Each of :data:`EVAL_FIGURES` averaged over the episodes (the definitions of
        :mod:`rov_gym.metrics`: ``mse_z`` in m^2 of the true depth, ``cost`` the task cost
        the leaderboard ranks, ...), ``terminations`` (count) and ``episodes`` with the
        per-seed figures.
    """
    import rov_gym  # noqa: F401  (registers the env)
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    env = gym.make(env_id, **dict(env_kwargs))
    agent = _PredictAgent(predict, reset)
    try:
        episodes = [
            episode_metrics(run_episode(agent, env, int(s)), env.unwrapped.config).as_dict()
            for s in seeds
        ]
    finally:
        env.close()
    out = {k: float(np.mean([e[k] for e in episodes])) for k in EVAL_FIGURES}
    out["terminations"] = int(sum(e["terminated"] for e in episodes))
    out["episodes"] = episodes
    return out


# ----------------------------------------------------------------------- construction
def _make_vec_env(config: TrainConfig, n_envs: int) -> Any:
    """The training envs: the batched env for PoseiBoT-Depth-v0, ``DummyVecEnv`` otherwise,
    sub-env ``i`` seeded by :func:`rov_gym.train.seeding.subenv_seeds`; episode statistics
    by ``VecMonitor``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    import rov_gym  # noqa: F401
    from rov_gym.train.seeding import subenv_seeds

    if config.env_id == rov_gym.ENV_ID:
        from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

        vec = PoseiBoTSB3VecEnv(n_envs, full_info=False, **config.env_kwargs)
    else:
        vec = DummyVecEnv([lambda: gym.make(config.env_id, **config.env_kwargs)] * n_envs)
    vec._seeds = subenv_seeds(config.seed, n_envs)  # what VecEnv.seed sets, per sub-env
    vec = VecMonitor(vec)
    if config.wrappers:
        from rov_gym.wrappers import vec_wrapped

        vec = vec_wrapped(vec, config.wrappers, config.task_config())
    return vec


def _normalize_kwargs(hp: Mapping[str, Any]) -> dict | None:
    norm = hp.get("normalize", False)
    if norm is False:
        return None
    kwargs = {"norm_obs": True, "norm_reward": True}
    if isinstance(norm, dict):
        kwargs.update(norm)
    kwargs["gamma"] = float(hp.get("gamma", 0.99))
    return kwargs


def _algo_kwargs(config: TrainConfig, env: Any) -> dict:
    hp = dict(config.hyperparams)
    kwargs = {k: v for k, v in hp.items() if k not in hpmod.EXTRA_KEYS}
    kwargs["policy_kwargs"] = hpmod.policy_kwargs_for_sb3(hp.get("policy_kwargs", {}))
    for key in ("learning_rate", "clip_range"):
        if key in kwargs:
            kwargs[key] = hpmod.schedule_value(key, kwargs[key])
    if "train_freq" in kwargs and isinstance(kwargs["train_freq"], list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = hp.get("noise_type")
    if noise is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        n_act = env.action_space.shape[0]
        cls = NormalActionNoise if noise == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(np.zeros(n_act), hp["noise_std"] * np.ones(n_act))
    return kwargs


def build(config: TrainConfig) -> tuple[Any, Any, Any]:
    """The model, its (possibly VecNormalize-wrapped) training env and the VecNormalize or None."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(config.n_threads)
    hp = config.hyperparams
    env = _make_vec_env(config, hp.get("n_envs", 1))
    vec_normalize = None
    norm = _normalize_kwargs(hp)
    if norm is not None:
        env = vec_normalize = VecNormalize(env, **norm)
    cls = hpmod.algorithm_class(config.algo)
    kwargs = _algo_kwargs(config, env)
    if config.impl == "sbx":
        from rov_gym.train import sbx_backend

        cls = sbx_backend.algorithm_class(config.algo)
        kwargs = sbx_backend.model_kwargs(config.algo, kwargs)
    tb = str(config.out / "tb") if config.tensorboard else None
    model = cls(
        "MlpPolicy",
        env,
        seed=config.seed,
        device=config.device,
        tensorboard_log=tb,
        verbose=config.verbose,
        **kwargs,
    )
    return model, env, vec_normalize


def _predictor(model: Any, vec_normalize: Any | None, pipeline: Any = None) -> Callable:
    """``obs -> action`` of the model on the env's own observations, as the saved agent acts:
    the transforms, the observation normalization, the policy, the action transform."""

    def predict(obs: np.ndarray) -> np.ndarray:
        if pipeline:
            obs = pipeline.observation(obs)
        if vec_normalize is not None:
            obs = vec_normalize.normalize_obs(obs)
        action = model.predict(obs, deterministic=True)[0]
        return pipeline.action(action) if pipeline else action

    return predict


# ----------------------------------------------------------------------- checkpoints
def _optimizers(algo: str, model: Any) -> dict:
    if algo == "ppo":
        return {"policy": model.policy.optimizer}
    opts = {"actor": model.actor.optimizer, "critic": model.critic.optimizer}
    if algo == "sac" and getattr(model, "ent_coef_optimizer", None) is not None:
        opts["ent_coef"] = model.ent_coef_optimizer
    return opts


def _vecnorm_state(vec_normalize: Any | None) -> dict | None:
    if vec_normalize is None:
        return None
    from rov_gym.train.agent_io import normalization_to_json

    state = normalization_to_json(vec_normalize)
    state["returns"] = np.asarray(vec_normalize.returns, dtype=np.float64).tolist()
    return state


def save_checkpoint(
    path: Path, config: TrainConfig, model: Any, vec_normalize: Any | None, wall_time: float
) -> Path:
    """Write the resumable training state to ``path`` (plain data only) and return it."""
    import torch
    from safetensors.torch import save as save_tensors

    path.mkdir(parents=True, exist_ok=True)
    if config.impl == "sbx":  # the flax states, optimizers and keys as plain arrays
        from rov_gym.train.sbx_backend import save_state

        save_state(path, model)
    else:
        state = {k: v.detach().cpu().contiguous() for k, v in model.policy.state_dict().items()}
        atomic_write_bytes(path / "policy.safetensors", save_tensors(state))
        extra = {name: opt.state_dict() for name, opt in _optimizers(config.algo, model).items()}
        if config.algo == "sac" and getattr(model, "log_ent_coef", None) is not None:
            extra["log_ent_coef"] = model.log_ent_coef.detach().cpu().clone()
        tmp = path / ".optimizers.pt.tmp"
        torch.save(extra, tmp)
        os.replace(tmp, path / "optimizers.pt")
    buffer = getattr(model, "replay_buffer", None)
    if buffer is not None:
        arrays = {
            name: getattr(buffer, name)
            for name in ("observations", "actions", "rewards", "dones", "timeouts")
        }
        if not buffer.optimize_memory_usage:
            arrays["next_observations"] = buffer.next_observations
        arrays["pos_full"] = np.array([buffer.pos, int(buffer.full)], dtype=np.int64)
        tmp = path / ".replay_buffer.npz.tmp"
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path / "replay_buffer.npz")
    counters = {
        "num_timesteps": int(model.num_timesteps),
        "wall_time": float(wall_time),
        "vec_normalize": _vecnorm_state(vec_normalize),
        "config": config.to_json(),
    }
    atomic_write_json(path / "state.json", counters)
    atomic_write_json(
        path.parent / "latest.json", {"checkpoint": path.name, "num_timesteps": model.num_timesteps}
    )
    _prune_checkpoints(path.parent, keep=KEEP_CHECKPOINTS)
    return path


#: Checkpoint folders kept per run (the newest ones; a replay buffer makes each one large).
KEEP_CHECKPOINTS = 2


def _prune_checkpoints(folder: Path, keep: int) -> None:
    """Remove all but the ``keep`` newest ``step_<n>`` folders (after latest.json moved on)."""
    steps = []
    for child in folder.iterdir():
        name = child.name
        if child.is_dir() and name.startswith("step_") and name[5:].isdigit():
            steps.append((int(name[5:]), child))
    for _, child in sorted(steps)[:-keep]:
        shutil.rmtree(child, ignore_errors=True)


def find_checkpoint(path: Path) -> Path:
    """The checkpoint folder for ``--resume PATH``: a run folder (its latest) or a checkpoint."""
    path = Path(path)
    if (path / "state.json").is_file():
        return path
    latest = path / "checkpoints" / "latest.json"
    if not latest.is_file():
        raise TrainingError(
            f"--resume {path}: no checkpoint there (expected {latest} or a checkpoint folder "
            "with state.json)"
        )
    try:
        name = json.loads(latest.read_text())["checkpoint"]
    except (ValueError, KeyError, TypeError) as e:
        raise TrainingError(f"--resume {path}: {latest} is malformed ({e})") from e
    ckpt = latest.parent / str(name)
    if ckpt.parent != latest.parent or not (ckpt / "state.json").is_file():
        raise TrainingError(f"--resume {path}: {latest} names a missing checkpoint {name!r}")
    return ckpt


def read_checkpoint_config(ckpt: Path) -> dict:
    """The saved ``state.json`` of a checkpoint folder."""
    try:
        return json.loads((ckpt / "state.json").read_text())
    except (OSError, ValueError) as e:
        raise TrainingError(f"--resume: cannot read {ckpt / 'state.json'} ({e})") from e


def _read_policy(ckpt: Path) -> dict:
    from safetensors import SafetensorError
    from safetensors.torch import load as load_tensors

    path = ckpt / "policy.safetensors"
    try:
        return load_tensors(path.read_bytes())
    except (OSError, SafetensorError, ValueError, RuntimeError) as e:
        raise TrainingError(
            f"--resume: {path} is not a file rov-train wrote: it cannot be read as safetensors "
            f"({type(e).__name__}); it was refused"
        ) from None


def _read_optimizers(ckpt: Path) -> Any:
    import torch

    path = ckpt / "optimizers.pt"
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # UnpicklingError, RuntimeError, EOFError, ...: never retried unsafely
        # torch's own message advises weights_only=False, which would run the file's code:
        # it is not passed on
        raise TrainingError(
            f"--resume: {path} is not a file rov-train wrote: it cannot be "
            f"read as plain tensors ({type(e).__name__}); it was refused and nothing in it ran"
        ) from None


def verify_checkpoint(ckpt: Path) -> None:
    """Read every file of the checkpoint ``ckpt`` as plain data (safetensors, torch with
    ``weights_only=True``, ``.npz`` without pickles), so that ``--resume`` refuses a damaged
    or malicious checkpoint with a :class:`TrainingError` before any work."""
    from rov_gym.train.sbx_backend import STATE_FILE, read_state

    if (ckpt / STATE_FILE).is_file():  # an --impl sbx run: its learner state is one .npz
        try:
            read_state(ckpt)
        except (OSError, ValueError, EOFError) as e:
            raise TrainingError(
                f"--resume: {ckpt / STATE_FILE} cannot be read as plain arrays "
                f"({type(e).__name__}: {e}); it was refused"
            ) from None
    else:
        _read_policy(ckpt)
        _read_optimizers(ckpt)
    path = ckpt / "replay_buffer.npz"
    if path.is_file():
        try:
            with np.load(path, allow_pickle=False) as data:
                for name in data.files:
                    data[name]  # noqa: B018  (object arrays are refused here)
        except (OSError, ValueError, EOFError) as e:
            raise TrainingError(
                f"--resume: {path} cannot be read as plain arrays ({type(e).__name__}: {e}); "
                "it was refused"
            ) from None


def load_checkpoint(ckpt: Path, model: Any, vec_normalize: Any | None, algo: str) -> dict:
    """Restore weights, optimizers, replay buffer, normalization and counters into ``model``."""
    import torch

    state = read_checkpoint_config(ckpt)
    from rov_gym.train import sbx_backend

    if sbx_backend.is_sbx(model):
        try:
            sbx_backend.load_state(ckpt, model)
        except sbx_backend.ImplementationError as e:
            raise TrainingError(f"--resume: {e}") from None
    else:
        model.policy.load_state_dict(_read_policy(ckpt))
        extra = _read_optimizers(ckpt)
        for name, opt in _optimizers(algo, model).items():
            opt.load_state_dict(extra[name])
        if "log_ent_coef" in extra:
            with torch.no_grad():
                model.log_ent_coef.copy_(extra["log_ent_coef"])
    buffer = getattr(model, "replay_buffer", None)
    if buffer is not None and (ckpt / "replay_buffer.npz").is_file():
        with np.load(ckpt / "replay_buffer.npz", allow_pickle=False) as data:
            for name in data.files:
                if name == "pos_full":
                    buffer.pos, buffer.full = int(data[name][0]), bool(data[name][1])
                else:
                    getattr(buffer, name)[...] = data[name]
    vn = state.get("vec_normalize")
    if vec_normalize is not None and vn is not None:
        vec_normalize.obs_rms.mean = np.array(vn["obs_mean"])
        vec_normalize.obs_rms.var = np.array(vn["obs_var"])
        vec_normalize.obs_rms.count = vn["obs_count"]
        vec_normalize.ret_rms.mean = np.array(vn["ret_mean"])
        vec_normalize.ret_rms.var = np.array(vn["ret_var"])
        vec_normalize.ret_rms.count = vn["ret_count"]
        vec_normalize.returns = np.array(vn["returns"])
    model.num_timesteps = state["num_timesteps"]
    return state


# ----------------------------------------------------------------------- callbacks
def _make_callback(
    config: TrainConfig,
    vec_normalize: Any | None,
    history: list,
    best: dict,
    wall: dict,
) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    from rov_gym.wrappers import from_specs

    pipeline = from_specs(config.wrappers, config.task_config()) if config.wrappers else None

    class EvalCheckpoint(BaseCallback):
        """Periodic evaluation on held-out seeds (best agent kept) and periodic checkpoints."""

        def _init_callback(self) -> None:
            # the model's own counter: BaseCallback.num_timesteps is still 0 here (SB3 sets it
            # in on_training_start, after this), which on a resumed run scheduled an
            # evaluation at the resume step a second time
            now = self.model.num_timesteps
            self._next_eval = (now // config.eval_freq + 1) * config.eval_freq
            self._next_ckpt = (now // config.checkpoint_freq + 1) * config.checkpoint_freq

        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            # after the algorithm's update for the data collected so far, so that a
            # checkpoint holds the weights that belong to its step count
            now = self.model.num_timesteps
            if now >= self._next_eval:
                self._next_eval = (now // config.eval_freq + 1) * config.eval_freq
                run_evaluation(self.model)
            if now >= self._next_ckpt:
                self._next_ckpt = (now // config.checkpoint_freq + 1) * config.checkpoint_freq
                checkpoint(self.model)

    def run_evaluation(model: Any) -> dict:
        figures = evaluate(
            _predictor(model, vec_normalize, pipeline),
            config.env_id,
            config.env_kwargs,
            config.eval_seeds,
            reset=pipeline.reset if pipeline else None,  # memory transforms forget
        )
        row = {k: v for k, v in figures.items() if k != "episodes"}
        row["timesteps"] = int(model.num_timesteps)
        row["wall_time"] = wall["offset"] + time.perf_counter() - wall["start"]
        history.append(row)
        atomic_write_json(config.out / "evaluations.json", history)
        for key in EVAL_FIGURES:
            model.logger.record(f"eval/{key}", row[key])
        if best.get("cost") is None or row["cost"] < best["cost"]:
            best.update(row)
            _save(model, config.out / "best", row)
        return row

    def checkpoint(model: Any) -> None:
        wall_time = wall["offset"] + time.perf_counter() - wall["start"]
        save_checkpoint(
            config.out / "checkpoints" / f"step_{model.num_timesteps}",
            config,
            model,
            vec_normalize,
            wall_time,
        )

    def _save(model: Any, where: Path, row: dict) -> None:
        from rov_gym.train import sbx_backend

        impl = {"implementation": config.impl}
        if config.impl == "sbx":
            impl["implementation_versions"] = sbx_backend.versions()
        save_agent(
            where,
            algo=config.algo,
            # an SBX model is saved as the SB3 policy its actor's weights are copied into
            model=sbx_backend.torch_twin(model, config.algo) if config.impl == "sbx" else model,
            vec_normalize=vec_normalize,
            env_id=config.env_id,
            env_kwargs=config.env_kwargs,
            hyperparameters=config.hyperparams,
            seed=config.seed,
            timesteps=int(model.num_timesteps),
            wrappers=pipeline.specs() if pipeline else [],
            extra_metadata={
                "evaluation": {**row, "seeds": list(config.eval_seeds)},
                "training": {
                    **impl,
                    "scenario": config.scenario,
                    "budget_timesteps": config.timesteps,
                    "wall_time_s": row["wall_time"],
                    "n_threads": config.n_threads,
                    "device": str(model.device),  # the device used, not the one asked for
                    "n_envs": int(config.hyperparams.get("n_envs", 1)),
                    "vectorized_env": type(model.get_env().unwrapped).__name__,
                },
            },
        )

    cb = EvalCheckpoint()
    cb.run_evaluation = run_evaluation
    cb.save_agent_to = _save
    cb.checkpoint = checkpoint
    return cb


# ----------------------------------------------------------------------- the run
def record_run_totals(agent_dir: Path, timesteps: int, wall_time: float) -> None:
    """Add the whole run's step count and wall time to an agent's ``metadata.json``.

    The agent itself may come from an earlier evaluation (``best``); its own
    ``timesteps`` stay the steps it was trained for.
    """
    from rov_gym.train.agent_io import METADATA_FILE

    path = Path(agent_dir) / METADATA_FILE
    metadata = json.loads(path.read_text())
    training = metadata.setdefault("training", {})
    training["run_timesteps"] = int(timesteps)
    training["run_wall_time_s"] = float(wall_time)
    atomic_write_json(path, metadata)


def check_config(config: TrainConfig) -> None:
    """Raise :class:`TrainingError` for a config that cannot run to its end: step counts
    and threads out of range, evaluation seeds outside :data:`EVAL_SEED_RANGE`, or arrays
    (rollout or replay buffer, a minibatch) that do not fit in memory
    (:func:`check_memory_fits`). ``rov-train`` and :func:`run` call it before any work."""
    from rov_gym.errors import ParameterError, check_int
    from rov_gym.train.sbx_backend import ImplementationError, check_impl
    from rov_gym.train.seeding import SeedRangeError, check_training_seeds

    try:
        check_impl(config.impl, config.algo)
    except ImplementationError as e:
        raise TrainingError(str(e)) from None
    try:
        for name in ("timesteps", "eval_freq", "checkpoint_freq", "n_threads"):
            high = MAX_THREADS if name == "n_threads" else MAX_TIMESTEPS
            check_int(name, getattr(config, name), low=1, high=high)
        check_int("seed", config.seed, low=0, high=2**32 - 1)
        lo, hi = EVAL_SEED_RANGE
        seeds = list(config.eval_seeds)
        if not seeds or len(seeds) != len(set(seeds)):
            raise ParameterError(f"eval_seeds must be distinct seeds in [{lo}, {hi}], got {seeds}")
        for s in seeds:
            check_int("each of eval_seeds", s, low=lo, high=hi)
        check_training_seeds(config.seed, int(config.hyperparams.get("n_envs", 1)))
    except (ParameterError, SeedRangeError) as e:
        raise TrainingError(str(e)) from None
    check_memory_fits(config)


def check_memory_fits(config: TrainConfig) -> None:
    """Raise :class:`TrainingError`, with the estimate, when the run's rollout or replay
    buffer or a minibatch cannot fit in this machine's memory
    (:func:`rov_gym.train.hyperparams.memory_estimates`)."""
    import rov_gym  # noqa: F401
    from rov_gym.errors import ParameterError, check_memory

    try:
        env = gym.make(config.env_id, **config.env_kwargs)
    except gym.error.Error as e:
        raise TrainingError(f"--env {config.env_id!r}: {e}") from e
    except (TypeError, ValueError) as e:
        raise TrainingError(f"the env rejects --env-kwargs {config.env_kwargs}: {e}") from e
    try:
        n_obs = int(np.prod(env.observation_space.shape))
        n_act = int(np.prod(env.action_space.shape))
    finally:
        env.close()
    for name, value, nbytes, per, what in hpmod.memory_estimates(
        config.algo, config.hyperparams, n_obs, n_act
    ):
        try:
            check_memory(name, value, nbytes, per, what)
        except ParameterError as e:
            raise TrainingError(str(e)) from None


def prepare_output(out: Path, *, force: bool = False, resume: bool = False) -> None:
    """Make ``out`` the run's folder: checked (:func:`rov_gym.outputs.check_output_dir`), a
    previous run there removed with ``force``, marked as a run of rov-train; or TrainingError."""
    import shutil

    from rov_gym.outputs import OutputError, check_output_dir, is_run, write_marker

    try:
        check_output_dir(out, force=force, resume=resume, resumable=True)
    except OutputError as e:
        raise TrainingError(str(e)) from None
    if force and not resume and is_run(out):
        shutil.rmtree(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not resume:
            write_marker(out, "rov-train")
    except OSError as e:
        raise TrainingError(f"output folder {out} is not writable ({e.strerror or e})") from e


def run(
    config: TrainConfig,
    resume_from: Path | None = None,
    extra_callbacks: Sequence[Any] = (),
    force: bool = False,
) -> Any:
    """Train as ``config`` says (continuing from the checkpoint ``resume_from`` if given).

    Returns the trained SB3 model; the run's files are in ``config.out`` (module docstring).
    ``force`` replaces a previous run in ``config.out``; without it, one is refused.
    """
    from stable_baselines3.common.callbacks import CallbackList

    check_config(config)
    prepare_output(config.out, force=force, resume=resume_from is not None)
    atomic_write_json(config.out / "config.json", config.to_json())
    model, env, vec_normalize = build(config)
    history: list = []
    wall = {"start": time.perf_counter(), "offset": 0.0}
    if resume_from is not None:
        state = load_checkpoint(resume_from, model, vec_normalize, config.algo)
        wall["offset"] = state.get("wall_time", 0.0)
        evals = config.out / "evaluations.json"
        if evals.is_file():
            history = [
                r for r in json.loads(evals.read_text()) if r["timesteps"] <= model.num_timesteps
            ]
    best: dict = {}
    if history:
        best.update(min(history, key=lambda r: r["cost"]))
    done = int(model.num_timesteps)
    remaining = config.timesteps - done
    if remaining <= 0:
        raise TrainingError(
            f"the checkpoint is at {done} timesteps, which already reaches --timesteps "
            f"{config.timesteps}; ask for more"
        )
    callback = _make_callback(config, vec_normalize, history, best, wall)
    model.learn(
        total_timesteps=remaining,
        callback=CallbackList([callback, *extra_callbacks]),
        reset_num_timesteps=resume_from is None,
        progress_bar=config.progress_bar,
        tb_log_name=config.algo,
    )
    if history and history[-1]["timesteps"] == model.num_timesteps:
        row = history[-1]
    else:
        row = callback.run_evaluation(model)
    callback.save_agent_to(model, config.out / "final", row)
    callback.checkpoint(model)
    total_wall = wall["offset"] + time.perf_counter() - wall["start"]
    for name in ("best", "final"):
        record_run_totals(config.out / name, int(model.num_timesteps), total_wall)
    env.close()
    if config.plot:
        try:
            from rov_gym.train.plotting import plot_learning_curve

            plot_learning_curve(
                history,
                config.out / "learning_curve.png",
                title=f"{config.algo.upper()} on {config.env_id}",
            )
        except ImportError as e:  # matplotlib is the optional "plot" extra
            warnings.warn(f"no learning curve: matplotlib is not installed ({e})", stacklevel=2)
    return model


def _run_one(config: TrainConfig, force: bool) -> dict:
    """One seed's run in its own process (``run_seeds``); a summary of its best agent."""
    import torch

    torch.set_num_threads(config.n_threads)
    run(config, force=force)
    meta = json.loads((config.out / "best" / "metadata.json").read_text())
    return {"seed": config.seed, "out": str(config.out), "evaluation": meta.get("evaluation")}


def run_seeds(
    configs: Sequence[TrainConfig],
    *,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    family: Path | None = None,
    force: bool = False,
) -> list[dict]:
    """Train every config (one per seed): one after another, ``workers`` processes at a
    time, or as Ray tasks. The runs are independent and torch runs on one thread in each,
    so the weights do not depend on how they are shared out. ``family`` (the parent
    folder of the runs) is marked as a family of rov-train runs."""
    from rov_gym.outputs import write_marker

    for c in configs:
        check_config(c)
    if family is not None:
        # the whole family folder is one run: with force a previous run there (a family
        # with other seeds, or a single run) goes first, so that no seed_<k> or best/ of
        # it stays beside the new runs
        prepare_output(family, force=force)
        write_marker(family, "rov-train", {"family": [c.seed for c in configs]})
    quiet = [replace(c, progress_bar=False) for c in configs] if len(configs) > 1 else configs
    if backend == "ray":
        from rov_gym.ray_backend import ray_session

        with ray_session(workers, address) as ray:
            remote = ray.remote(num_cpus=1, max_retries=3)(_run_one)
            return ray.get([remote.remote(c, force) for c in quiet])
    if workers == 1 or len(quiet) == 1:
        return [_run_one(c, force) for c in quiet]
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(min(workers, len(quiet))) as pool:
        return pool.starmap(_run_one, [(c, force) for c in quiet])
