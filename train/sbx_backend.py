"""The JAX path of ``rov-train``: SAC and TD3 of ``sbx-rl`` (SB3's JAX port), saved as SB3 agents.

``rov-train --algo sac --impl sbx`` trains with ``sbx.SAC`` (``sbx.TD3`` for ``td3``)
instead of stable-baselines3's torch classes: the same API, replay buffer, VecEnv,
VecNormalize and callbacks, with each burst of gradient steps compiled by XLA into one
call. On this project's CPU that makes an off-policy run several times faster at the
same settings (``bench/offpolicy_speed.py`` measures it beside SB3 in one run). It is the
optional extra ``pip install 'rov-gym[jax]'``; ``--impl sb3`` (the default) needs no JAX.

What the run writes is the project's ordinary agent format, loaded by
:func:`rov_gym.train.agent_io.load_agent` with torch alone: SBX's own ``model.save`` is
a cloudpickle zip, which the project refuses, so the flax actor is copied into an SB3
policy of the same architecture (:func:`torch_twin`: each ``Dense`` kernel transposed
into the ``Linear`` weight SB3 names ``actor.latent_pi.<2k>``, ``actor.mu`` and
``actor.log_std`` for SAC, ``actor.mu.<2k>`` for TD3) and saved as every SB3 agent is.
The loaded agent acts as the JAX model does up to float32 rounding
(``tests/test_sbx_backend.py`` compares the two on the same observations and episodes).

Checkpoints hold the whole learner state as plain arrays: every leaf of the actor,
critic (with its target) and entropy-coefficient train states, optimizer states
included, and the JAX random keys, in ``jax_state.npz`` (read with
``allow_pickle=False``), restored into a freshly built model of the same settings by
their order in its pytree (:func:`save_state`, :func:`load_state`).
"""

from __future__ import annotations

import inspect
import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

#: The implementations ``rov-train --impl`` accepts, and the algorithms each one trains.
IMPLEMENTATIONS: dict[str, tuple[str, ...]] = {"sb3": ("ppo", "sac", "td3"), "sbx": ("sac", "td3")}
#: The file of a checkpoint that holds an SBX learner's state.
STATE_FILE = "jax_state.npz"
#: Activations an SBX policy may use (torch.nn class names, as the YAML files name them).
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "GELU", "SiLU", "LeakyReLU", "Sigmoid", "Softplus")


class ImplementationError(ValueError):
    """An implementation that cannot train the run asked for (or is not installed)."""


def check_impl(impl: str, algo: str) -> None:
    """Raise :class:`ImplementationError` unless ``impl`` can train ``algo`` here."""
    if impl not in IMPLEMENTATIONS:
        raise ImplementationError(f"--impl must be one of {list(IMPLEMENTATIONS)}, got {impl!r}")
    if algo not in IMPLEMENTATIONS[impl]:
        raise ImplementationError(
            f"--impl {impl} trains {' and '.join(IMPLEMENTATIONS[impl])}, not {algo}; "
            "use --impl sb3"
        )
    if impl == "sbx":
        try:
            import jax  # noqa: F401
            import sbx  # noqa: F401
        except ImportError as e:
            raise ImplementationError(
                f"--impl sbx needs sbx-rl and JAX ({e}): pip install 'rov-gym[jax]', "
                "or train with --impl sb3"
            ) from None


def versions() -> dict[str, str]:
    """The versions of sbx-rl, JAX and flax (for an agent's metadata)."""
    import flax
    import jax
    import sbx

    return {"sbx": sbx.__version__, "jax": jax.__version__, "flax": flax.__version__}


def algorithm_class(algo: str) -> type:
    """``sbx.SAC`` or ``sbx.TD3``."""
    from sbx import SAC, TD3

    return {"sac": SAC, "td3": TD3}[algo]


def _flax_activation(fn: Any) -> Any:
    name = fn if isinstance(fn, str) else getattr(fn, "__name__", repr(fn))
    table = _flax_table()
    if name not in table:
        raise ImplementationError(f"--impl sbx: activation_fn must be one of {_ACTIVATIONS}")
    return table[name]


#: Policy arguments an SBX SAC or TD3 policy and its torch twin share.
_SHARED_POLICY_KWARGS = ("net_arch", "activation_fn")


def model_kwargs(algo: str, kwargs: dict) -> dict:
    """The SB3-shaped constructor arguments of a run translated for ``sbx``.

    ``policy_kwargs`` may hold ``net_arch`` (a list: the same layers for actor and
    critic) and ``activation_fn``; SAC's ``log_std_init`` and ``use_sde`` are refused
    (SBX's SAC acts without gSDE, and ``log_std_init`` does nothing without it). Any other
    argument the SBX class does not take raises :class:`ImplementationError` naming it.
    """
    cls = algorithm_class(algo)
    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    unknown = sorted(k for k in kwargs if k not in allowed)
    if unknown:
        raise ImplementationError(
            f"--impl sbx: {algo} of sbx-rl takes no {unknown}; allowed: {sorted(allowed)}"
        )
    if kwargs.get("use_sde"):
        raise ImplementationError("--impl sbx: use_sde is not supported; use --impl sb3")
    out = dict(kwargs)
    pk = dict(out.get("policy_kwargs") or {})
    extra = sorted(set(pk) - set(_SHARED_POLICY_KWARGS))
    if extra:
        raise ImplementationError(
            f"--impl sbx: policy_kwargs {extra} are not supported (only "
            f"{list(_SHARED_POLICY_KWARGS)}; log_std_init does nothing without gSDE)"
        )
    if isinstance(pk.get("net_arch"), dict):
        raise ImplementationError("--impl sbx: net_arch must be one list of layer sizes")
    if "activation_fn" in pk:
        pk["activation_fn"] = _flax_activation(pk["activation_fn"])
    out["policy_kwargs"] = pk
    return out


def is_sbx(model: Any) -> bool:
    """Whether ``model`` is an sbx-rl model (its policy holds flax train states)."""
    return type(model).__module__.startswith("sbx.")


# ----------------------------------------------------------------------------- export
def _dense_layers(params: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    inner = params["params"]
    names = sorted(inner, key=lambda k: int(k.rsplit("_", 1)[1]))
    if not all(n.startswith("Dense_") for n in names):
        raise ImplementationError(f"unexpected layers in the flax actor: {names}")
    return [(np.asarray(inner[n]["kernel"]), np.asarray(inner[n]["bias"])) for n in names]


def torch_twin(model: Any, algo: str) -> SimpleNamespace:
    """An SB3 policy of ``model``'s architecture holding its actor's weights.

    Returns an object with ``policy`` (a ``stable_baselines3`` ``SACPolicy`` or
    ``TD3Policy`` on the CPU; the critics keep their fresh weights, acting needs the actor
    only), which :func:`rov_gym.train.agent_io.save_agent` takes in place of the model.
    """
    import torch

    policy = model.policy
    net_arch = list(policy.net_arch_pi)
    act = getattr(policy, "activation_fn", None)
    names = {v: k for k, v in _flax_table().items()}
    activation = names.get(act, "ReLU")
    if algo == "sac":
        from stable_baselines3.sac.policies import SACPolicy as cls
    else:
        from stable_baselines3.td3.policies import TD3Policy as cls
    with torch.random.fork_rng(devices=[]):
        twin = cls(policy.observation_space, policy.action_space, lambda _: 0.0,
                   net_arch=net_arch, activation_fn=getattr(torch.nn, activation))  # fmt: skip
    layers = _dense_layers(policy.actor_state.params)
    if algo == "sac":
        targets = [f"actor.latent_pi.{2 * k}" for k in range(len(net_arch))]
        targets += ["actor.mu", "actor.log_std"]
    else:
        targets = [f"actor.mu.{2 * k}" for k in range(len(net_arch) + 1)]
    if len(targets) != len(layers):
        raise ImplementationError(
            f"the flax actor has {len(layers)} dense layers, the SB3 twin {len(targets)}"
        )
    state = twin.state_dict()
    for name, (kernel, bias) in zip(targets, layers):
        w, b = state[f"{name}.weight"], state[f"{name}.bias"]
        if tuple(w.shape) != kernel.T.shape or tuple(b.shape) != bias.shape:
            raise ImplementationError(
                f"{name}: flax kernel {kernel.shape} does not fit SB3 weight {tuple(w.shape)}"
            )
        state[f"{name}.weight"] = torch.as_tensor(np.ascontiguousarray(kernel.T), dtype=w.dtype)
        state[f"{name}.bias"] = torch.as_tensor(np.array(bias), dtype=b.dtype)
    twin.load_state_dict(state)
    twin.set_training_mode(False)
    return SimpleNamespace(policy=twin, device=torch.device("cpu"))


def _flax_table() -> dict[str, Any]:
    import flax.linen as nn

    return {"ReLU": nn.relu, "Tanh": nn.tanh, "ELU": nn.elu, "GELU": nn.gelu,
            "SiLU": nn.silu, "LeakyReLU": nn.leaky_relu, "Sigmoid": nn.sigmoid,
            "Softplus": nn.softplus}  # fmt: skip


# ------------------------------------------------------------------------- checkpoints
def _learner_state(model: Any) -> dict:
    state = {
        "actor_state": model.policy.actor_state,
        "qf_state": model.policy.qf_state,
        "key": model.key,
        "policy_key": getattr(model.policy, "key", None),
        "noise_key": getattr(model.policy, "noise_key", None),
    }
    if getattr(model, "ent_coef_state", None) is not None:
        state["ent_coef_state"] = model.ent_coef_state
    return {k: v for k, v in state.items() if v is not None}


def save_state(path: Path, model: Any) -> Path:
    """Write every leaf of ``model``'s learner state to ``path / STATE_FILE`` (plain arrays)."""
    import jax

    leaves, _ = jax.tree_util.tree_flatten(_learner_state(model))
    arrays = {f"leaf_{i:05d}": np.asarray(leaf) for i, leaf in enumerate(leaves)}
    tmp = Path(path) / f".{STATE_FILE}.tmp"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, Path(path) / STATE_FILE)
    return Path(path) / STATE_FILE


def read_state(path: Path) -> list[np.ndarray]:
    """The leaves of a checkpoint's ``STATE_FILE``, in order (``allow_pickle=False``)."""
    with np.load(Path(path) / STATE_FILE, allow_pickle=False) as data:
        names = sorted(data.files)
        return [data[n] for n in names]


def load_state(path: Path, model: Any) -> None:
    """Restore a state written by :func:`save_state` into ``model`` (same settings)."""
    import jax
    import jax.numpy as jnp

    template = _learner_state(model)
    leaves, treedef = jax.tree_util.tree_flatten(template)
    saved = read_state(path)
    if len(saved) != len(leaves):
        raise ImplementationError(
            f"{Path(path) / STATE_FILE} holds {len(saved)} arrays, the model's state has "
            f"{len(leaves)}: it belongs to other settings"
        )
    for i, (a, b) in enumerate(zip(saved, leaves)):
        if a.shape != np.shape(b):
            raise ImplementationError(
                f"{Path(path) / STATE_FILE}: array {i} has shape {a.shape}, expected {np.shape(b)}"
            )

    def cast(saved_leaf: np.ndarray, like: Any) -> Any:
        if isinstance(like, (bool, int, float)):  # a Python number in the state (a counter)
            return type(like)(saved_leaf.item())
        return jnp.asarray(saved_leaf, dtype=like.dtype)

    restored = jax.tree_util.tree_unflatten(treedef, [cast(a, b) for a, b in zip(saved, leaves)])
    model.policy.actor_state = restored["actor_state"]
    model.policy.qf_state = restored["qf_state"]
    model.key = restored["key"]
    for name in ("policy_key", "noise_key"):
        if name in restored:
            setattr(model.policy, name.replace("policy_", ""), restored[name])
    if "ent_coef_state" in restored:
        model.ent_coef_state = restored["ent_coef_state"]
