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
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.atomic import atomic_write_bytes
from rov_gym.atomic import atomic_write_json as _atomic_write_json

FORMAT_NAME = "rov-gym-agent"
FORMAT_VERSION = 1
MODEL_FILE = "model.safetensors"
TORCH_MODEL_FILE = "model.pt"
NORMALIZATION_FILE = "normalization.json"
METADATA_FILE = "metadata.json"
WRAPPERS_FILE = "wrappers.json"
ALGOS = ("ppo", "sac", "td3")
#: Activation functions a saved policy may name (torch.nn class names).
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
#: Policy constructor arguments that matter for acting, with the JSON types they may have.
_POLICY_KWARGS: dict[str, dict[str, tuple[type, ...]]] = {
    "ppo": {
        "net_arch": (list, dict),
        "activation_fn": (str,),
        "ortho_init": (bool,),
        "use_sde": (bool,),
        "log_std_init": (int, float),
        "full_std": (bool,),
        "use_expln": (bool,),
        "squash_output": (bool,),
        "share_features_extractor": (bool,),
    },
    "sac": {
        "net_arch": (list, dict),
        "activation_fn": (str,),
        "use_sde": (bool,),
        "log_std_init": (int, float),
        "use_expln": (bool,),
        "clip_mean": (int, float),
        "n_critics": (int,),
        "share_features_extractor": (bool,),
    },
    "td3": {
        "net_arch": (list, dict),
        "activation_fn": (str,),
        "n_critics": (int,),
        "share_features_extractor": (bool,),
    },
}
_PICKLE_SUFFIXES = (".pkl", ".pickle", ".zip", ".cloudpickle", ".joblib")


class AgentFormatError(ValueError):
    """An agent directory is missing a file, or a file is malformed or inconsistent."""


# --------------------------------------------------------------------------- helpers
def atomic_write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON (finite numbers only) to ``path`` atomically."""
    _atomic_write_json(path, obj, indent=2, sort_keys=True, allow_nan=False)


def _jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays, tuples and classes made JSON-serializable."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, type):
        return value.__name__
    return value


def policy_kwargs_to_json(algo: str, constructor_parameters: Mapping[str, Any]) -> dict:
    """The acting-relevant policy constructor arguments of a stable-baselines3 policy as JSON.

    Parameters
    ----------
    algo
        ``"ppo"``, ``"sac"`` or ``"td3"``.
    constructor_parameters
        ``policy._get_constructor_parameters()``.
    """
    out = {}
    for key in _POLICY_KWARGS[algo]:
        if key not in constructor_parameters or constructor_parameters[key] is None:
            continue
        value = constructor_parameters[key]
        if key == "activation_fn":
            value = value.__name__
        out[key] = _jsonable(value)
    extractor = constructor_parameters.get("features_extractor_class")
    if extractor is not None and extractor.__name__ != "FlattenExtractor":
        raise ValueError(
            f"only the FlattenExtractor features extractor can be saved, got {extractor.__name__}"
        )
    return out


def _space_to_json(space: Any) -> dict:
    return {
        "shape": list(space.shape),
        "low": np.asarray(space.low, dtype=np.float64).tolist(),
        "high": np.asarray(space.high, dtype=np.float64).tolist(),
    }


def library_versions() -> dict[str, str]:
    """Versions of the libraries a trained agent depends on."""
    import sys

    import gymnasium
    import stable_baselines3
    import torch

    import rov_gym

    return {
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "rov_gym": rov_gym.__version__,
    }


def normalization_to_json(vec_normalize: Any | None) -> dict:
    """The statistics of a ``VecNormalize`` wrapper (or ``None``: no normalization) as JSON."""
    if vec_normalize is None:
        return {"norm_obs": False, "norm_reward": False}
    rms, ret = vec_normalize.obs_rms, vec_normalize.ret_rms
    return {
        "norm_obs": bool(vec_normalize.norm_obs),
        "norm_reward": bool(vec_normalize.norm_reward),
        "clip_obs": float(vec_normalize.clip_obs),
        "clip_reward": float(vec_normalize.clip_reward),
        "epsilon": float(vec_normalize.epsilon),
        "gamma": float(vec_normalize.gamma),
        "obs_mean": np.asarray(rms.mean, dtype=np.float64).tolist(),
        "obs_var": np.asarray(rms.var, dtype=np.float64).tolist(),
        "obs_count": float(rms.count),
        "ret_mean": float(np.asarray(ret.mean).reshape(-1)[0]),
        "ret_var": float(np.asarray(ret.var).reshape(-1)[0]),
        "ret_count": float(ret.count),
    }


def _acting_state_dict(algo: str, policy: Any) -> dict:
    state = policy.state_dict()
    if algo == "ppo":
        keys = list(state)
    else:  # SAC and TD3 act with the actor alone; critics stay with the checkpoints
        keys = [k for k in state if k.startswith("actor.")]
    return {k: state[k].detach().to("cpu", copy=True).float().contiguous() for k in keys}


def save_agent(
    path: str | os.PathLike,
    *,
    algo: str,
    model: Any,
    vec_normalize: Any | None,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    hyperparameters: Mapping[str, Any],
    seed: int,
    timesteps: int,
    wrappers: list | None = None,
    extra_metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write a trained stable-baselines3 model as an agent directory (see the module docstring).

    Every file is written atomically; the metadata file is written last, so a reader
    that finds it finds the weights and statistics that belong to it.

    Parameters
    ----------
    path
        The agent directory (created if missing).
    algo
        ``"ppo"``, ``"sac"`` or ``"td3"``.
    model
        The stable-baselines3 model (its ``policy`` is saved).
    vec_normalize
        The ``VecNormalize`` wrapper it was trained behind, or ``None``.
    env_id, env_kwargs, hyperparameters, seed, timesteps
        Recorded in ``metadata.json``.
    wrappers
        The transforms the model was trained through (:meth:`rov_gym.wrappers.Pipeline.specs`),
        written to ``wrappers.json``; ``None`` or empty: none.
    extra_metadata
        More JSON-serializable entries for ``metadata.json`` (evaluation figures,
        wall time, ...).

    Returns
    -------
    Path
        The agent directory.
    """
    from safetensors.torch import save as save_tensors

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    tensors = _acting_state_dict(algo, model.policy)
    atomic_write_bytes(out / MODEL_FILE, save_tensors(tensors))
    atomic_write_json(out / NORMALIZATION_FILE, normalization_to_json(vec_normalize))
    if wrappers:
        atomic_write_json(out / WRAPPERS_FILE, _jsonable(list(wrappers)))
    elif (out / WRAPPERS_FILE).exists():
        (out / WRAPPERS_FILE).unlink()
    policy = model.policy
    metadata = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "env_id": env_id,
        "env_kwargs": _jsonable(dict(env_kwargs)),
        "algo": algo,
        "policy": {
            "class": type(policy).__name__,
            "policy_kwargs": policy_kwargs_to_json(algo, policy._get_constructor_parameters()),
        },
        "observation_space": _space_to_json(policy.observation_space),
        "action_space": _space_to_json(policy.action_space),
        "hyperparameters": _jsonable(dict(hyperparameters)),
        "seed": int(seed),
        "timesteps": int(timesteps),
        "versions": library_versions(),
    }
    if extra_metadata:
        metadata.update(_jsonable(dict(extra_metadata)))
    atomic_write_json(out / METADATA_FILE, metadata)
    return out


# --------------------------------------------------------------------------- loading
def _fail(path: Path, problem: str) -> AgentFormatError:
    return AgentFormatError(f"{path}: {problem}")


def _looks_like_pickle(path: Path) -> bool:
    with open(path, "rb") as f:
        head = f.read(2)
    # pickle protocols 2-5 start with PROTO (0x80) and the protocol number
    return len(head) == 2 and head[0] == 0x80 and 2 <= head[1] <= 5


def _read_json(path: Path) -> Any:
    if not path.is_file():
        raise _fail(path, "file is missing")
    if _looks_like_pickle(path):
        raise _fail(path, "is a pickle file where JSON data is expected; pickles are never loaded")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise _fail(path, f"is not UTF-8 text ({e})") from e

    def reject_constant(name: str) -> None:
        raise ValueError(f"non-finite number {name}")

    try:
        return json.loads(text, parse_constant=reject_constant)
    except ValueError as e:
        raise _fail(path, f"is not valid JSON ({e})") from e


def _require(path: Path, data: Mapping, key: str, types: tuple[type, ...]) -> Any:
    if key not in data:
        raise _fail(path, f"missing key {key!r}")
    value = data[key]
    if isinstance(value, bool) and bool not in types:
        raise _fail(path, f"{key!r} must be {'/'.join(t.__name__ for t in types)}, got a bool")
    if not isinstance(value, types):
        raise _fail(
            path,
            f"{key!r} must be {'/'.join(t.__name__ for t in types)}, got {type(value).__name__}",
        )
    return value


def _finite_vector(path: Path, data: Mapping, key: str, n: int, positive: bool = False):
    value = _require(path, data, key, (list,))
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise _fail(path, f"{key!r} must be a list of numbers ({e})") from e
    if arr.shape != (n,):
        raise _fail(path, f"{key!r} must have {n} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise _fail(path, f"{key!r} has non-finite values")
    if positive and np.any(arr < 0):
        raise _fail(path, f"{key!r} must be non-negative")
    return arr


def _parse_space(path: Path, data: Mapping, key: str) -> Any:
    from gymnasium import spaces

    spec = _require(path, data, key, (dict,))
    shape = _require(path, spec, "shape", (list,))
    if len(shape) != 1 or not isinstance(shape[0], int) or isinstance(shape[0], bool):
        raise _fail(path, f"{key}.shape must be [n] with an integer n, got {shape}")
    if not 1 <= shape[0] <= 100_000:
        raise _fail(path, f"{key}.shape must be [n] with 1 <= n <= 100000, got {shape}")
    n = shape[0]
    low = _finite_vector(path, spec, "low", n)
    high = _finite_vector(path, spec, "high", n)
    if np.any(low > high):
        raise _fail(path, f"{key}: low must not exceed high")
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), (n,), np.float32)


def _check_net_arch(path: Path, net_arch: Any) -> None:
    def layers(v: Any, where: str) -> None:
        if not isinstance(v, list) or not all(
            isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 4096 for x in v
        ):
            raise _fail(path, f"{where} must be a list of layer sizes in [1, 4096], got {v!r}")

    if isinstance(net_arch, dict):
        unknown = set(net_arch) - {"pi", "vf", "qf"}
        if unknown:
            raise _fail(path, f"net_arch has unknown keys {sorted(unknown)} (allowed: pi, vf, qf)")
        for k, v in net_arch.items():
            layers(v, f"net_arch[{k!r}]")
    else:
        layers(net_arch, "net_arch")


def _policy_kwargs(path: Path, algo: str, raw: Mapping) -> dict:
    import torch.nn as nn

    allowed = _POLICY_KWARGS[algo]
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise _fail(
            path,
            f"policy_kwargs has unknown keys {unknown} (allowed for {algo}: {sorted(allowed)})",
        )
    kwargs = {}
    for key, value in raw.items():
        _require(path, raw, key, allowed[key])
        if isinstance(value, float) and not math.isfinite(value):
            raise _fail(path, f"policy_kwargs.{key} must be finite")
        if key == "net_arch":
            _check_net_arch(path, value)
        if key == "activation_fn":
            if value not in ACTIVATIONS:
                raise _fail(
                    path, f"activation_fn {value!r} is not one of the allowed {list(ACTIVATIONS)}"
                )
            value = getattr(nn, value)
        kwargs[key] = value
    return kwargs


def _read_tensors(directory: Path) -> tuple[Path, dict]:
    import torch

    st = directory / MODEL_FILE
    pt = directory / TORCH_MODEL_FILE
    if st.is_file():
        from safetensors import SafetensorError
        from safetensors.torch import load as load_tensors

        if _looks_like_pickle(st):
            raise _fail(st, "is a pickle file where safetensors data is expected")
        try:
            return st, load_tensors(st.read_bytes())
        except (SafetensorError, ValueError, RuntimeError, OSError) as e:
            raise _fail(st, f"is not a valid safetensors file ({e})") from e
    if pt.is_file():
        try:
            data = torch.load(pt, map_location="cpu", weights_only=True)
        except Exception as e:  # torch raises UnpicklingError, RuntimeError, EOFError, ...
            # torch's own message advises weights_only=False, which would run the file's code:
            # it is not passed on
            raise _fail(
                pt,
                f"cannot be read as plain tensors ({type(e).__name__}); it was refused without "
                "running anything in it. Re-export the agent with save_agent (safetensors)",
            ) from None
        if not isinstance(data, dict) or not all(
            isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in data.items()
        ):
            raise _fail(pt, "must hold a dict of named tensors")
        return pt, data
    raise _fail(st, f"file is missing (nor is there a {TORCH_MODEL_FILE})")


class LearnedAgent:
    """A trained policy loaded from an agent directory, with the ``predict`` shape of SB3.

    Build it with :func:`load_agent`. ``predict`` applies the saved observation
    normalization, runs the policy and returns an action in the environment's action
    space (float32).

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
        self, path: Path, metadata: dict, normalization: dict, policy: Any, pipeline: Any = None
    ) -> None:
        self.path = path
        self.metadata = metadata
        self.normalization = normalization
        self.policy = policy
        self.pipeline = pipeline
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space
        self._norm_obs = bool(normalization.get("norm_obs", False))
        if self._norm_obs:
            self._mean = np.asarray(normalization["obs_mean"], dtype=np.float64)
            self._std = np.sqrt(
                np.asarray(normalization["obs_var"], dtype=np.float64) + normalization["epsilon"]
            )
            self._clip = float(normalization["clip_obs"])

    def normalize_observation(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the policy saw it during training (VecNormalize's formula)."""
        obs = np.asarray(observation)
        if not self._norm_obs:
            return obs.astype(np.float32)
        return np.clip((obs - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)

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
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim not in (1, 2):
            raise ValueError(f"observation must be one (n,) or a batch (k, n), got {obs.shape}")
        if self.pipeline:
            obs = self.pipeline.observation(obs)
        n = self.observation_space.shape[0]
        if obs.shape[-1:] != (n,):
            raise ValueError(
                f"observation must have shape ({n},) or (k, {n}) (after the agent's wrappers), "
                f"got {obs.shape}"
            )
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
    import torch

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


def load_agent(path: str | os.PathLike) -> LearnedAgent:
    """Load an agent directory written by :func:`save_agent`; nothing is unpickled.

    Raises
    ------
    AgentFormatError
        A file is missing, is not what it should be (a pickle, invalid JSON or
        safetensors), lacks keys, has tensors of the wrong shape or non-finite values.
    """
    import torch

    directory = Path(path)
    if not directory.is_dir():
        raise AgentFormatError(f"{directory}: agent directory does not exist")
    for f in sorted(directory.iterdir()):
        if f.suffix.lower() in _PICKLE_SUFFIXES:
            raise _fail(f, "pickle-type files are not accepted in an agent directory; remove it")

    meta_path = directory / METADATA_FILE
    metadata = _read_json(meta_path)
    if not isinstance(metadata, dict):
        raise _fail(meta_path, f"must hold a JSON object, got {type(metadata).__name__}")
    if metadata.get("format") != FORMAT_NAME:
        raise _fail(meta_path, f"'format' must be {FORMAT_NAME!r}, got {metadata.get('format')!r}")
    version = _require(meta_path, metadata, "format_version", (int,))
    if version > FORMAT_VERSION:
        raise _fail(
            meta_path, f"format_version {version} is newer than this loader's ({FORMAT_VERSION})"
        )
    algo = _require(meta_path, metadata, "algo", (str,))
    if algo not in ALGOS:
        raise _fail(meta_path, f"'algo' must be one of {list(ALGOS)}, got {algo!r}")
    _require(meta_path, metadata, "env_id", (str,))
    _require(meta_path, metadata, "env_kwargs", (dict,))
    policy_spec = _require(meta_path, metadata, "policy", (dict,))
    raw_kwargs = _require(meta_path, policy_spec, "policy_kwargs", (dict,))
    kwargs = _policy_kwargs(meta_path, algo, raw_kwargs)
    obs_space = _parse_space(meta_path, metadata, "observation_space")
    act_space = _parse_space(meta_path, metadata, "action_space")

    norm_path = directory / NORMALIZATION_FILE
    normalization = _read_json(norm_path)
    if not isinstance(normalization, dict):
        raise _fail(norm_path, f"must hold a JSON object, got {type(normalization).__name__}")
    if _require(norm_path, normalization, "norm_obs", (bool,)):
        n = obs_space.shape[0]
        _finite_vector(norm_path, normalization, "obs_mean", n)
        _finite_vector(norm_path, normalization, "obs_var", n, positive=True)
        for key in ("clip_obs", "epsilon"):
            v = _require(norm_path, normalization, key, (int, float))
            if not (math.isfinite(v) and v > 0):
                raise _fail(norm_path, f"{key!r} must be a positive finite number, got {v}")

    try:
        policy = _build_policy(algo, obs_space, act_space, kwargs)
    except (TypeError, ValueError, RuntimeError) as e:
        raise _fail(meta_path, f"policy cannot be built from these settings ({e})") from e
    model_path, tensors = _read_tensors(directory)
    expected = _acting_state_dict(algo, policy)
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        raise _fail(
            model_path,
            f"tensor names do not match the policy: missing {missing}, unexpected {extra}",
        )
    for key, ref in expected.items():
        t = tensors[key]
        if tuple(t.shape) != tuple(ref.shape):
            raise _fail(
                model_path,
                f"tensor {key!r} has shape {tuple(t.shape)}, expected {tuple(ref.shape)}",
            )
        if not t.is_floating_point():
            raise _fail(model_path, f"tensor {key!r} must be floating point, got {t.dtype}")
        if not bool(torch.isfinite(t).all()):
            raise _fail(model_path, f"tensor {key!r} has non-finite values")
    policy.load_state_dict({k: v.float() for k, v in tensors.items()}, strict=False)
    policy.set_training_mode(False)
    pipeline = None
    wrappers_path = directory / WRAPPERS_FILE
    if wrappers_path.exists():
        from rov_gym.wrappers import from_specs

        specs = _read_json(wrappers_path)
        if not isinstance(specs, list):
            raise _fail(wrappers_path, f"must hold a JSON list, got {type(specs).__name__}")
        try:
            pipeline = from_specs(specs)  # names from a fixed registry, numbers only
        except ValueError as e:
            raise _fail(wrappers_path, str(e)) from e
    return LearnedAgent(directory, metadata, normalization, policy, pipeline)
