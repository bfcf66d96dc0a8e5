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

The parts: this module holds the run's configuration (:class:`TrainConfig`), its checks,
the model's construction and the run itself; the periodic evaluation is
:mod:`rov_gym.train.evaluation`, the callbacks that run it and the checkpoints during
training are :mod:`rov_gym.train.callbacks`, the checkpoint files
:mod:`rov_gym.train.checkpoints` (their names are re-exported here).
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rov_gym.train import hyperparams as hpmod
from rov_gym.train.agent_io import atomic_write_json
from rov_gym.train.checkpoints import (
    KEEP_CHECKPOINTS,
    find_checkpoint,
    load_checkpoint,
    read_checkpoint_config,
    save_checkpoint,
    verify_checkpoint,
)
from rov_gym.train.envs import constant_task_observation, make_vec_env, seed_subenvs
from rov_gym.train.errors import TrainingError
from rov_gym.train.evaluation import EVAL_FIGURES, evaluate, task_config
from rov_gym.train.mixture import combined_cost

__all__ = [
    "EVAL_FIGURES",
    "EVAL_SEEDS",
    "EVAL_SEED_RANGE",
    "KEEP_CHECKPOINTS",
    "MAX_THREADS",
    "MAX_TIMESTEPS",
    "TrainConfig",
    "TrainingError",
    "build",
    "check_config",
    "check_memory_fits",
    "evaluate",
    "find_checkpoint",
    "load_checkpoint",
    "prepare_output",
    "read_checkpoint_config",
    "record_run_totals",
    "run",
    "run_seeds",
    "save_checkpoint",
    "verify_checkpoint",
]

#: Seeds of the periodic evaluations: apart from the leaderboard's seeds (0-9) and the
#: test seeds of ``rov_gym.train.compare`` (1000-1009).
EVAL_SEEDS = (900, 901, 902, 903, 904)
#: The evaluation seeds a run may use: 900-999, so that the agent kept as ``best`` is never
#: chosen on the seeds it is scored on.
EVAL_SEED_RANGE = (900, 999)
#: The largest step counts (``timesteps``, ``eval_freq``, ``checkpoint_freq``) and torch threads.
MAX_TIMESTEPS = 10**12
MAX_THREADS = 1024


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
    #: scenarios mixed in (rov_gym.train.mixture.Component), each stepped by its share of
    #: the sub-envs; empty: every sub-env is the run's own env
    mixture: tuple = ()

    def __post_init__(self) -> None:
        if self.hyperparams.get("gamma_per_second") is not None:  # the discount per second
            try:
                dt = float(self.task_config().control_period)
                self.hyperparams = hpmod.gamma_from_per_second(self.hyperparams, dt)
            except (hpmod.HyperparameterError, TypeError, ValueError) as e:
                raise TrainingError(f"gamma_per_second: {e}") from None

    def to_json(self) -> dict:
        d = asdict(self)
        d["out"] = str(self.out)
        d["eval_seeds"] = list(self.eval_seeds)
        d["mixture"] = [c.to_json() for c in self.mixture]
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
        return task_config(self.env_id, self.env_kwargs)

    def reward_weights(self) -> list[float]:
        """Each component's reward weight (:func:`rov_gym.train.mixture.reward_weights`);
        ``[1.0]`` without a mixture."""
        if not self.mixture:
            return [1.0]
        from rov_gym.train.mixture import reward_weights

        return reward_weights(self.env_id, [kwargs for _, kwargs in self.components()])

    def components(self) -> list[tuple[str | None, Mapping[str, Any]]]:
        """``(scenario, env kwargs)`` of the run's own env, then of each mixed-in one."""
        return [(self.scenario, self.env_kwargs),
                *((c.scenario, c.env_kwargs) for c in self.mixture)]  # fmt: skip


# ----------------------------------------------------------------------- construction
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

    from rov_gym.train.seeding import subenv_seeds

    torch.set_num_threads(config.n_threads)
    hp = config.hyperparams
    env = make_vec_env(config, hp.get("n_envs", 1))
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
    # the model's set_random_seed has just seeded the env with seed + i: the sub-envs'
    # own seeds go back before the first reset
    seed_subenvs(env, subenv_seeds(config.seed, hp.get("n_envs", 1)))
    return model, env, vec_normalize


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
    if config.mixture:
        from rov_gym import ENV_ID
        from rov_gym.train.mixture import MixtureError, split_envs

        if config.env_id != ENV_ID:
            raise TrainingError(f"a mixture (--mix) trains on {ENV_ID} only, "
                                f"not {config.env_id}")  # fmt: skip
        try:
            split_envs(int(config.hyperparams.get("n_envs", 1)),
                       [c.share for c in config.mixture])  # fmt: skip
        except MixtureError as e:
            raise TrainingError(str(e)) from None
    if config.wrappers:  # the transforms against each env (a randomized period, ...)
        from rov_gym.wrappers import from_specs

        for scenario, kwargs in config.components():
            try:
                from_specs(config.wrappers, task_config(config.env_id, kwargs))
            except ValueError as e:
                where = (
                    f" (on the mixed-in scenario {scenario})"
                    if kwargs is not config.env_kwargs
                    else ""
                )
                raise TrainingError(f"env_wrapper{where}: {e}") from None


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


def rollout_unit(config: TrainConfig) -> int | None:
    """The steps SB3 adds to the count at a time: PPO's whole rollouts (``n_steps x
    n_envs``), SAC's and TD3's ``train_freq`` steps of every sub-env; ``None`` when it
    trains per episode (no fixed unit)."""
    hp = config.hyperparams
    n_envs = int(hp.get("n_envs", 1))
    if config.algo == "ppo":
        return int(hp.get("n_steps", 2048)) * n_envs
    freq = hp.get("train_freq", 1)
    if isinstance(freq, (list, tuple)):
        if len(freq) != 2 or str(freq[1]) != "step":
            return None
        freq = freq[0]
    return int(freq) * n_envs


def planned_timesteps(config: TrainConfig, done: int = 0) -> int:
    """The step count a run from ``done`` steps to ``config.timesteps`` ends at: rounded
    up to whole :func:`rollout_unit` (what SB3's ``learn`` runs)."""
    unit = rollout_unit(config)
    remaining = max(0, config.timesteps - done)
    if not unit:
        return config.timesteps
    return done + -(-remaining // unit) * unit


def summary_line(config: TrainConfig, num_timesteps: int, wall: float, best: dict,
                 baselines: dict) -> str:  # fmt: skip
    """The last line of a run: steps, wall time, the best evaluation and PD and MPC on
    the same seeds, where the agents are."""
    refs = ", ".join(f"{name} {fig['cost']:.3g}" for name, fig in baselines.items())
    text = f"rov-train: done: {num_timesteps:,} steps in {wall:.0f} s"
    if best:
        text += f"; best task cost {best['cost']:.3g} at {best['timesteps']:,} steps"
        if refs:
            text += f" ({refs} on the same seeds)"
    return text + f"; agents in {config.out / 'best'} and {config.out / 'final'}"


def prepare_output(out: Path, *, force: bool = False, resume: bool = False) -> None:
    """Make ``out`` the run's folder: checked (:func:`rov_gym.outputs.check_output_dir`), a
    previous run there removed with ``force``, marked as a run of rov-train; or TrainingError."""

    from rov_gym.outputs import OutputError, check_output_dir, is_run, write_marker

    try:
        check_output_dir(out, force=force, resume=resume, resumable=True, command="rov-train")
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

    from rov_gym.train.callbacks import HeldOutEvaluation, PeriodicCheckpoint, RunClock, StepsBar
    from rov_gym.wrappers import from_specs

    _start_output(config, force=force, resume=resume_from is not None)
    model, env, vec_normalize = build(config)
    clock = RunClock()
    history = _resumed_history(config, model, vec_normalize, resume_from, clock)
    done = int(model.num_timesteps)
    remaining = config.timesteps - done
    if remaining <= 0:
        raise TrainingError(
            f"the checkpoint is at {done} timesteps, which already reaches --timesteps "
            f"{config.timesteps}; ask for more"
        )
    pipeline = from_specs(config.wrappers, config.task_config()) if config.wrappers else None
    planned = planned_timesteps(config, done)
    bar = StepsBar(planned, done, enabled=config.progress_bar)
    if planned != config.timesteps:
        print(f"rov-train: {config.algo.upper()} trains in whole units of "
              f"{rollout_unit(config):,} steps, so this run takes {planned:,} steps for "
              f"--timesteps {config.timesteps:,}")  # fmt: skip
    baselines = _baselines_once(config)
    evaluation = HeldOutEvaluation(config, vec_normalize, pipeline, clock, history,
                                   say=bar.write, baselines=baselines)  # fmt: skip
    checkpoint = PeriodicCheckpoint(config, vec_normalize, clock)
    try:
        model.learn(
            total_timesteps=remaining,
            callback=CallbackList([evaluation, checkpoint, bar, *extra_callbacks]),
            reset_num_timesteps=resume_from is None,
            tb_log_name=config.algo,
        )
    finally:
        bar.close()
    _finish(config, model, env, evaluation, checkpoint, clock, baselines)
    return model


def _start_output(config: TrainConfig, *, force: bool, resume: bool) -> None:
    """The config checked (with a warning for a task the observation cannot tell apart),
    ``config.out`` prepared and its ``config.json`` written."""
    check_config(config)
    warning = constant_task_observation(config)
    if warning:
        print(f"rov-train: warning: {warning}", file=sys.stderr, flush=True)
    prepare_output(config.out, force=force, resume=resume)
    atomic_write_json(config.out / "config.json", config.to_json())


def _resumed_history(config: TrainConfig, model: Any, vec_normalize: Any,
                     resume_from: Path | None, clock: Any) -> list:  # fmt: skip
    """With ``resume_from``: the checkpoint loaded into ``model`` (and ``vec_normalize``),
    ``clock`` set to its wall time, and the evaluations up to its step; else ``[]``."""
    if resume_from is None:
        return []
    state = load_checkpoint(resume_from, model, vec_normalize, config.algo)
    clock.offset = state.get("wall_time", 0.0)
    evals = config.out / "evaluations.json"
    if not evals.is_file():
        return []
    return [r for r in json.loads(evals.read_text()) if r["timesteps"] <= model.num_timesteps]


def _baselines_once(config: TrainConfig) -> Callable[[], dict]:
    """A function giving PD's and MPC's figures on the evaluation seeds, computed on its
    first call only; a mixture's figures are the geometric mean over its components, a
    custom env the classical agents cannot drive gives none."""
    from rov_gym.train.evaluation import baseline_figures

    refs: dict = {}

    def baselines() -> dict:
        if "computed" not in refs:
            try:
                parts = [baseline_figures(config.env_id, kwargs, config.eval_seeds, ("pd", "mpc"))
                         for _, kwargs in config.components()]  # fmt: skip
            except Exception:  # a custom env the classical agents cannot drive
                parts = [{}]
            refs["figures"] = (
                parts[0]
                if len(parts) == 1
                else {
                    name: {key: combined_cost([p[name][key] for p in parts]) for key in figs}
                    for name, figs in parts[0].items()
                    if all(name in p for p in parts)
                }
            )
            refs["computed"] = True
        return refs["figures"]

    return baselines


def _finish(config: TrainConfig, model: Any, env: Any, evaluation: Any, checkpoint: Any,
            clock: Any, baselines: Callable[[], dict]) -> None:  # fmt: skip
    """After learning: ``final/`` saved with its evaluation (the last one if it was at this
    step), the last checkpoint, the run's totals in ``best/`` and ``final/``, the env
    closed, the learning curve and notes written, and the summary line printed."""
    history = evaluation.history
    if history and history[-1]["timesteps"] == model.num_timesteps:
        row = history[-1]
    else:
        row = evaluation.evaluate(model)
    evaluation.save_agent(model, config.out / "final", row)
    checkpoint.save(model)
    total_wall = clock.elapsed()
    for name in ("best", "final"):
        record_run_totals(config.out / name, int(model.num_timesteps), total_wall)
    env.close()
    from rov_gym.train.plotting import finish_run  # rounding note, PD check, learning curve

    lines = finish_run(config, history, evaluation.best or {}, int(model.num_timesteps),
                       baselines=baselines())  # fmt: skip
    print(summary_line(config, int(model.num_timesteps), total_wall, evaluation.best or {},
                       lines), flush=True)  # fmt: skip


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
