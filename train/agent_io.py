"""Trained agents as plain-data directories: save them, and load them without unpickling.

An agent directory holds three files, none of which is code:

``model.safetensors``
    The policy weights needed to act (PPO: the whole actor-critic policy; SAC and
    TD3: the actor only), float32 tensors keyed as in the stable-baselines3 policy's
    ``state_dict``. A ``model.pt`` read with ``torch.load(..., weights_only=True)`` is
    accepted in its place.
``normalization.json``
    The VecNormalize statistics the policy was trained behind (observation mean and
    variance, clip and epsilon; reward statistics kept for reference).
``metadata.json``
    Environment id and kwargs, algorithm, policy architecture, observation and action
    spaces, hyperparameters, seed, timesteps, evaluation figures, library versions and
    training wall time.
``wrappers.json`` (when the agent was trained through wrappers)
    The learner's transforms of :mod:`rov_gym.wrappers` as ``[{"name", "kwargs"}, ...]``:
    the agent applies them itself, so that it acts on the env's own observations and
    returns the env's own actions.

:func:`load_agent` checks every file against what the metadata says (keys, tensor
shapes, finiteness, JSON types) and raises :class:`AgentFormatError` naming the file
and the problem, because the leaderboard loads agents that other people send.

Loading needs neither torch nor stable-baselines3: the deterministic action of an MLP
policy is :mod:`rov_gym.train.inference`'s float64 path, built from the tensors alone,
so ``pip install 'rov-gym[eval]'`` scores learned agents. The torch policy
(:attr:`LearnedAgent.policy`) is built when it is first needed: a stochastic action, a
policy state, a policy that acts only through torch, or a ``model.pt`` file; these need
``pip install 'rov-gym[train]'``.
"""

from __future__ import annotations

import copy
import functools
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.errors import ParameterError
from rov_gym.train.agent_checks import (
    AgentFormatError,
    acting_tensor_shapes,
    actor_hidden,
    acts_through_torch,
    check_normalization,
    check_tensors,
    fail,
    parse_space,
    policy_kwargs,
    read_json,
    read_tensors,
    require,
)
from rov_gym.train.agent_save import (  # noqa: F401  (the saving half, re-exported)
    _PICKLE_SUFFIXES,
    _POLICY_KWARGS,
    ALGOS,
    ENV_IDS,
    FORMAT_NAME,
    FORMAT_VERSION,
    METADATA_FILE,
    MODEL_FILE,
    NORMALIZATION_FILE,
    TORCH_MODEL_FILE,
    TRAIN_EXTRA,
    WRAPPERS_FILE,
    _acting_state_dict,
    _jsonable,
    _space_to_json,
    atomic_write_json,
    library_versions,
    normalization_to_json,
    policy_kwargs_to_json,
    save_agent,
)
from rov_gym.train.inference import DEFAULT_ACTIVATION, MLPActor, actor_from_weights, mlp_actor


# --------------------------------------------------------------------------- loading
class LearnedAgent:
    """A trained policy loaded from an agent directory, with the ``predict`` shape of SB3.

    Build it with :func:`load_agent`. ``predict`` applies the saved observation
    normalization, runs the policy and returns an action in the environment's action
    space (float32). A deterministic action of an MLP policy is computed in float64 by
    :mod:`rov_gym.train.inference`, each row alone, so a batch gives every observation
    the action it gets alone; it needs no torch.

    Parameters
    ----------
    path, metadata, normalization, pipeline
        The agent directory, its metadata and statistics, its transforms (or None).
    policy
        The SB3 policy (torch), or None to build it with ``build_policy`` when first
        needed.
    actor
        The float64 actor; None: :func:`rov_gym.train.inference.mlp_actor` of ``policy``.
    spaces
        ``(observation_space, action_space)`` of the policy; needed without ``policy``.
    build_policy
        A callable without arguments returning the torch policy (it may raise
        ``ImportError`` where torch is not installed).

    Attributes
    ----------
    metadata : dict
        The contents of ``metadata.json``.
    normalization : dict
        The contents of ``normalization.json``.
    path : Path
        The agent directory.
    """

    def __init__(
        self,
        path: Path,
        metadata: dict,
        normalization: dict,
        policy: Any = None,
        pipeline: Any = None,
        *,
        actor: MLPActor | None = None,
        spaces: tuple[Any, Any] | None = None,
        build_policy: Any = None,
    ) -> None:
        self.path = path
        self.metadata = metadata
        self.normalization = normalization
        self._policy = policy
        self._build_policy = build_policy
        self.pipeline = pipeline
        if policy is not None:
            self.observation_space = policy.observation_space
            self.action_space = policy.action_space
        elif spaces is not None:
            self.observation_space, self.action_space = spaces
        else:
            raise ValueError("a LearnedAgent needs its policy or its spaces")
        self._norm_obs = bool(normalization.get("norm_obs", False))
        if self._norm_obs:
            self._mean = np.asarray(normalization["obs_mean"], dtype=np.float64)
            self._std = np.sqrt(
                np.asarray(normalization["obs_var"], dtype=np.float64) + normalization["epsilon"]
            )
            self._clip = float(normalization["clip_obs"])
        # the deterministic action in float64, one row at a time (train/inference.py)
        if actor is None and policy is not None:
            actor = mlp_actor(str(metadata.get("algo")), policy)
        self._actor = actor
        if actor is None and policy is None and build_policy is None:
            raise ValueError("a LearnedAgent needs a policy, an actor or a way to build one")

    @property
    def policy(self) -> Any:
        """The stable-baselines3 policy (torch), built from the saved tensors when first
        read; it needs torch and stable-baselines3 (:data:`TRAIN_EXTRA`)."""
        if self._policy is None:
            if self._build_policy is None:
                raise RuntimeError(f"{self.path}: this agent has no torch policy")
            self._policy = self._build_policy()
        return self._policy

    def normalize_observation(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the policy saw it during training (VecNormalize's formula)."""
        obs = np.asarray(observation)
        if not self._norm_obs:
            return obs.astype(np.float32)
        return np.clip((obs - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)

    def for_env(self, env: Any) -> LearnedAgent:
        """This agent for ``env`` (a PoseiBoT-Depth env, or its ``TaskConfig``).

        An agent whose transforms take their numbers from the env they act on (``from_env``:
        the physical action range of ``TrimAction``, the loop of the memory transforms, a
        residual agent's base controller) gets a pipeline built for ``env``'s configuration
        (the same policy and statistics, a copy of this object); any other agent is returned
        as it is, acting exactly as recorded.
        """
        if not (self.pipeline and self.pipeline.follows_env()):
            return self
        from rov_gym.config import TaskConfig
        from rov_gym.wrappers import from_specs

        config = env if isinstance(env, TaskConfig) else getattr(env.unwrapped, "config", None)
        if not isinstance(config, TaskConfig):
            raise ParameterError(
                f"a learned agent acts on PoseiBoT-Depth envs only, got {type(env).__name__}"
            )
        bound = copy.copy(self)
        bound.pipeline = from_specs(self.pipeline.specs(), config)
        return bound

    def reset(self) -> None:
        """Start of an episode: the memory transforms of the pipeline (if any) forget."""
        if self.pipeline:
            self.pipeline.reset()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The action for ``observation`` (one, shape ``(n_obs,)``, or a batch ``(k, n_obs)``).

        Returns
        -------
        (action, state)
            ``action`` has shape ``(n_act,)`` or ``(k, n_act)``, float32, inside the
            action space; ``state`` is the policy's state for the next step (passed
            through by a memoryless policy), reset where ``episode_start`` is True.
        """
        try:
            raw = np.asarray(observation)
        except (TypeError, ValueError):  # a ragged list
            raw = np.asarray(None)
        if raw.dtype.kind not in "iuf" or raw.ndim not in (1, 2):
            raise ParameterError(
                f"observation must be real numbers, one (n,) or a batch (k, n), got dtype "
                f"{raw.dtype} and shape {raw.shape}"
            )
        obs = raw.astype(np.float32, copy=False)
        if self.pipeline:
            obs = self.pipeline.observation(obs)
        n = self.observation_space.shape[0]
        if obs.shape[-1:] != (n,):
            raise ValueError(
                f"observation must have shape ({n},) or (k, {n}) (after the agent's wrappers), "
                f"got {obs.shape}"
            )
        if deterministic and self._actor is not None and state is None:
            # a memoryless MLP policy: the float64 path, the same action alone or in a batch
            x = self.normalize_observation(obs)
            action = self._actor(x.reshape(-1, n)).reshape(*x.shape[:-1], -1)
        else:
            # the policy's own state (a recurrent policy's hidden state; SB3's memoryless
            # policies pass it through) goes back to the caller, episode_start with it
            action, state = self.policy.predict(
                self.normalize_observation(obs), state, episode_start, deterministic=deterministic
            )
        action = np.clip(action, self.action_space.low, self.action_space.high)
        if self.pipeline:
            action = self.pipeline.action(action)
        return np.asarray(action, dtype=np.float32), state

    def batched(self, n: int) -> _BatchedLearnedAgent:
        """This agent acting on ``n`` episodes at once (one forward pass for the batch)."""
        return _BatchedLearnedAgent(self, n)

    def __repr__(self) -> str:
        return f"LearnedAgent({self.metadata.get('algo')!r}, path={str(self.path)!r})"


class _BatchedLearnedAgent:
    """A learned agent on ``n`` episodes at once (``rov_gym.rollout.run_batch``'s shape)."""

    def __init__(self, agent: LearnedAgent, n: int) -> None:
        self.agent, self.n = agent, int(n)
        self.state: Any = None

    def reset(self, mask: Any = None) -> None:
        """Episode starts (all, or where ``mask``): the pipeline's memory transforms forget."""
        if self.agent.pipeline:
            self.agent.pipeline.reset(mask)

    def predict_batch(self, observations: np.ndarray, episode_start: Any = None) -> np.ndarray:
        """``(n, n_act)`` actions for ``(n, n_obs)`` observations; the batch's policy state
        is carried from one call to the next (the policy clears it where ``episode_start``
        is True, as SB3's recurrent policies do)."""
        action, self.state = self.agent.predict(observations, self.state, episode_start)
        return action


def _build_policy(algo: str, obs_space: Any, act_space: Any, kwargs: dict) -> Any:
    """A fresh SB3 policy of ``algo`` for these checked JSON settings (torch)."""
    import torch
    import torch.nn as nn

    kwargs = dict(kwargs)
    if "activation_fn" in kwargs:  # a name of agent_checks.ACTIVATIONS
        kwargs["activation_fn"] = getattr(nn, kwargs["activation_fn"])
    if algo == "ppo":
        from stable_baselines3.common.policies import ActorCriticPolicy as cls
    elif algo == "sac":
        from stable_baselines3.sac.policies import SACPolicy as cls
    else:
        from stable_baselines3.td3.policies import TD3Policy as cls
    # building draws initial weights from torch's global RNG; keep the caller's stream intact
    with torch.random.fork_rng(devices=[]):
        policy = cls(obs_space, act_space, lambda _: 0.0, **kwargs)
    return policy.to("cpu")


def _task_config(path: Path, metadata: Mapping) -> Any:
    """The env's own validation of the recorded ``env_id`` and ``env_kwargs``."""
    from rov_gym.config import ENV_KWARGS, TaskConfig
    from rov_gym.errors import check_keys

    env_id = require(path, metadata, "env_id", (str,))
    if env_id not in ENV_IDS:
        raise fail(path, f"'env_id' must be one of {list(ENV_IDS)}, got {env_id!r}")
    env_kwargs = require(path, metadata, "env_kwargs", (dict,))
    try:
        check_keys("env_kwargs", env_kwargs, ENV_KWARGS)
        return TaskConfig.from_kwargs(**env_kwargs)
    except (ValueError, TypeError) as e:
        raise fail(path, f"env_kwargs are refused by {env_id}: {e}") from None


def load_agent(path: str | os.PathLike) -> LearnedAgent:
    """Load an agent directory written by :func:`save_agent`; nothing is unpickled.

    Every file is checked before anything is built from it
    (:mod:`rov_gym.train.agent_checks`): regular files only, size caps before reading,
    depth-limited finite JSON, the env's own validation of ``env_kwargs``, a bounded
    policy, the wrappers checked against the env, tensors finite in float32.

    Raises
    ------
    AgentFormatError
        (a ``ValueError``) naming the file and the problem, in one line.
    """
    directory = Path(path)
    _check_directory(directory)
    meta_path = directory / METADATA_FILE
    metadata, algo = _read_metadata(meta_path)
    config = _task_config(meta_path, metadata)
    obs_space = parse_space(meta_path, metadata, "observation_space")
    act_space = parse_space(meta_path, metadata, "action_space")
    n_obs, n_act = obs_space.shape[0], act_space.shape[0]
    policy_spec = require(meta_path, metadata, "policy", (dict,))
    raw_kwargs = require(meta_path, policy_spec, "policy_kwargs", (dict,))
    kwargs = policy_kwargs(meta_path, algo, raw_kwargs, n_obs, n_act)
    normalization = _read_normalization(directory / NORMALIZATION_FILE, obs_space)
    pipeline = _read_pipeline(directory / WRAPPERS_FILE, config)
    expected_obs = pipeline.observation_size(config.n_obs) if pipeline else config.n_obs
    if (n_obs, n_act) != (expected_obs, config.n_act):
        raise fail(
            meta_path,
            f"the policy's spaces ({n_obs} observations, {n_act} actions) do not match the "
            f"env of env_kwargs through its wrappers ({expected_obs}, {config.n_act})",
        )
    model_path, tensors = read_tensors(directory, MODEL_FILE, TORCH_MODEL_FILE)
    if acts_through_torch(algo, kwargs):  # built now: its tensors are those SB3 makes
        policy = _torch_policy(meta_path, algo, obs_space, act_space, kwargs)
        expected = {k: tuple(v.shape) for k, v in _acting_state_dict(algo, policy).items()}
        weights = check_tensors(model_path, tensors, expected)
        _load_weights(policy, weights)
        return LearnedAgent(directory, metadata, normalization, policy, pipeline or None)
    expected = acting_tensor_shapes(algo, n_obs, n_act, kwargs)
    weights = check_tensors(model_path, tensors, expected)
    actor = actor_from_weights(
        algo,
        n_obs,
        actor_hidden(algo, kwargs),
        kwargs.get("activation_fn", DEFAULT_ACTIVATION[algo]),
        weights,
        act_space.low,
        act_space.high,
    )
    build = functools.partial(_built_policy, meta_path, algo, obs_space, act_space, kwargs, weights)
    return LearnedAgent(directory, metadata, normalization, None, pipeline or None,
                        actor=actor, spaces=(obs_space, act_space), build_policy=build)  # fmt: skip


def _check_directory(directory: Path) -> None:
    """``directory`` exists and holds no pickle-type file."""
    if not directory.is_dir():
        raise AgentFormatError(f"{directory}: agent directory does not exist")
    for f in sorted(directory.iterdir()):
        if f.suffix.lower() in _PICKLE_SUFFIXES:
            raise fail(f, "pickle-type files are not accepted in an agent directory; remove it")


def _read_metadata(meta_path: Path) -> tuple[dict, str]:
    """``metadata.json``, a JSON object of this format (a version this loader reads), and
    its algorithm."""
    metadata = read_json(meta_path)
    if not isinstance(metadata, dict):
        raise fail(meta_path, f"must hold a JSON object, got {type(metadata).__name__}")
    if metadata.get("format") != FORMAT_NAME:
        raise fail(meta_path, f"'format' must be {FORMAT_NAME!r}, got {metadata.get('format')!r}")
    version = require(meta_path, metadata, "format_version", (int,))
    if version > FORMAT_VERSION:
        raise fail(
            meta_path, f"format_version {version} is newer than this loader's ({FORMAT_VERSION})"
        )
    algo = require(meta_path, metadata, "algo", (str,))
    if algo not in ALGOS:
        raise fail(meta_path, f"'algo' must be one of {list(ALGOS)}, got {algo!r}")
    return metadata, algo


def _read_normalization(norm_path: Path, obs_space: Any) -> dict:
    """``normalization.json``, a JSON object; its statistics checked against the
    observation space when it normalizes observations."""
    normalization = read_json(norm_path)
    if not isinstance(normalization, dict):
        raise fail(norm_path, f"must hold a JSON object, got {type(normalization).__name__}")
    if require(norm_path, normalization, "norm_obs", (bool,)):
        check_normalization(norm_path, normalization, obs_space)
    return normalization


def _torch_policy(meta_path: Path, algo: str, obs_space: Any, act_space: Any, kwargs: dict) -> Any:
    """:func:`_build_policy`, its failures as one-line errors (torch missing: ImportError)."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        if acts_through_torch(algo, kwargs):
            why = f"this {algo} policy (gSDE with a squashed or clipped mean) acts through torch"
        else:
            why = "a stochastic action or a policy state needs the agent's torch policy"
        raise ImportError(
            f"{meta_path.parent}: {why}, and {e.name or 'torch'} is not installed: {TRAIN_EXTRA}"
        ) from None
    try:
        return _build_policy(algo, obs_space, act_space, kwargs)
    except (TypeError, ValueError, RuntimeError, AssertionError) as e:
        raise fail(meta_path, f"policy cannot be built from these settings ({e})") from None


def _load_weights(policy: Any, weights: Mapping[str, np.ndarray]) -> None:
    """The checked float32 ``weights`` into ``policy`` (SAC and TD3 critics stay unset)."""
    import torch

    state = {k: torch.from_numpy(np.array(v, dtype=np.float32)) for k, v in weights.items()}
    policy.load_state_dict(state, strict=False)
    policy.set_training_mode(False)


def _built_policy(
    meta_path: Path, algo: str, obs_space: Any, act_space: Any, kwargs: dict, weights: Mapping
) -> Any:
    """The torch policy of a loaded agent, built when first needed (LearnedAgent.policy)."""
    policy = _torch_policy(meta_path, algo, obs_space, act_space, kwargs)
    _load_weights(policy, weights)
    return policy


def _read_pipeline(path: Path, config: Any) -> Any:
    """The agent's transforms of ``wrappers.json`` (an empty pipeline without the file)."""
    from rov_gym.wrappers import Pipeline, from_specs

    if not os.path.lexists(path):  # a dangling or looping link exists: read_json refuses it
        return Pipeline()
    specs = read_json(path)
    if not isinstance(specs, list):
        raise fail(path, f"must hold a JSON list, got {type(specs).__name__}")
    try:
        return from_specs(specs, config)  # names from a fixed registry, numbers only
    except ValueError as e:
        raise fail(path, str(e)) from None
