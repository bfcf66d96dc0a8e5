"""Saving trained agents as plain-data directories (the files :mod:`rov_gym.train.agent_io`
describes and loads): the weights as safetensors, the normalization, the metadata and the
transforms as JSON, each written atomically."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.atomic import atomic_write_bytes
from rov_gym.atomic import atomic_write_json as _atomic_write_json
from rov_gym.train.agent_checks import POLICY_KWARGS

FORMAT_NAME = "rov-gym-agent"
FORMAT_VERSION = 1
MODEL_FILE = "model.safetensors"
TORCH_MODEL_FILE = "model.pt"
NORMALIZATION_FILE = "normalization.json"
METADATA_FILE = "metadata.json"
WRAPPERS_FILE = "wrappers.json"
ALGOS = ("ppo", "sac", "td3")
#: The env ids an agent may have been trained on.
ENV_IDS = ("PoseiBoT-Depth-v0",)
#: What installs torch and stable-baselines3, for the errors that need them.
TRAIN_EXTRA = "pip install 'rov-gym[train]'"
#: Policy constructor arguments that matter for acting (:mod:`rov_gym.train.agent_checks`).
_POLICY_KWARGS = POLICY_KWARGS
_PICKLE_SUFFIXES = (".pkl", ".pickle", ".zip", ".cloudpickle", ".joblib")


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
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    _write_arrays(out, algo, model.policy, vec_normalize, wrappers)
    metadata = _metadata(algo, model.policy, env_id, env_kwargs, hyperparameters, seed, timesteps)
    if extra_metadata:
        metadata.update(_jsonable(dict(extra_metadata)))
    atomic_write_json(out / METADATA_FILE, metadata)  # last: it vouches for the files above
    return out


def _write_arrays(out: Path, algo: str, policy: Any, vec_normalize: Any | None,
                  wrappers: list | None) -> None:  # fmt: skip
    """The files the metadata describes: the acting weights (safetensors), the
    normalization statistics and the transforms (``wrappers.json``, removed when none)."""
    from safetensors.torch import save as save_tensors

    tensors = _acting_state_dict(algo, policy)
    atomic_write_bytes(out / MODEL_FILE, save_tensors(tensors))
    atomic_write_json(out / NORMALIZATION_FILE, normalization_to_json(vec_normalize))
    if wrappers:
        atomic_write_json(out / WRAPPERS_FILE, _jsonable(list(wrappers)))
    elif (out / WRAPPERS_FILE).exists():
        (out / WRAPPERS_FILE).unlink()


def _metadata(algo: str, policy: Any, env_id: str, env_kwargs: Mapping[str, Any],
              hyperparameters: Mapping[str, Any], seed: int, timesteps: int) -> dict:  # fmt: skip
    """The entries of ``metadata.json`` every agent directory has (format, task, policy
    and spaces, training, library versions)."""
    return {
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
