"""Checkpoints of a training run: the resumable state as plain data, written and read back.

Nothing here unpickles: the weights are safetensors, the optimizer states a torch file
read with ``weights_only=True``, the replay buffer an ``.npz`` read with
``allow_pickle=False``, the counters JSON (module docstring of
:mod:`rov_gym.train.training`). A file that cannot be read that way is refused with a
:class:`~rov_gym.train.errors.TrainingError` before any work (:func:`verify_checkpoint`).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.atomic import atomic_write, atomic_write_bytes
from rov_gym.train.agent_io import atomic_write_json
from rov_gym.train.errors import TrainingError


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
    path: Path, config: Any, model: Any, vec_normalize: Any | None, wall_time: float
) -> Path:
    """Write the resumable training state to ``path`` (plain data only) and return it.

    ``config`` is the run's :class:`rov_gym.train.training.TrainConfig` (its ``algo`` and
    ``to_json()`` are used). Files: ``policy.safetensors`` (the policy's weights),
    ``optimizers.pt`` (the optimizer states, plain tensors; an ``--impl sbx`` run writes
    ``jax_state.npz`` in their place, :mod:`rov_gym.train.sbx_backend`), ``replay_buffer.npz`` (SAC,
    TD3), ``state.json`` (step count, wall time, VecNormalize statistics, the config);
    ``latest.json`` beside the folder names it, and older folders beyond
    :data:`KEEP_CHECKPOINTS` are removed.
    """
    import torch
    from safetensors.torch import save as save_tensors

    path.mkdir(parents=True, exist_ok=True)
    if getattr(config, "impl", "sb3") == "sbx":  # flax states, optimizers, keys: plain arrays
        from rov_gym.train.sbx_backend import save_state

        save_state(path, model)
    else:
        state = {k: v.detach().cpu().contiguous() for k, v in model.policy.state_dict().items()}
        atomic_write_bytes(path / "policy.safetensors", save_tensors(state))
        extra = {name: opt.state_dict() for name, opt in _optimizers(config.algo, model).items()}
        if config.algo == "sac" and getattr(model, "log_ent_coef", None) is not None:
            extra["log_ent_coef"] = model.log_ent_coef.detach().cpu().clone()
        # atomically: an error removes the temporary file, the previous checkpoint stays whole
        atomic_write(path / "optimizers.pt", lambda f: torch.save(extra, f), binary=True)
    buffer = getattr(model, "replay_buffer", None)
    if buffer is not None:
        arrays = {
            name: getattr(buffer, name)
            for name in ("observations", "actions", "rewards", "dones", "timeouts")
        }
        if not buffer.optimize_memory_usage:
            arrays["next_observations"] = buffer.next_observations
        arrays["pos_full"] = np.array([buffer.pos, int(buffer.full)], dtype=np.int64)
        atomic_write(path / "replay_buffer.npz", lambda f: np.savez(f, **arrays), binary=True)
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

    from rov_gym.train import sbx_backend

    state = read_checkpoint_config(ckpt)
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
