"""Hyperparameters in the RL Baselines3 Zoo layout: one YAML file per algorithm, keyed by env id.

Each ``train/<algo>.yaml`` maps an environment id to a dictionary whose keys are the
algorithm's constructor arguments plus the Zoo's extra keys (:data:`EXTRA_KEYS`).
``policy_kwargs`` and ``normalize`` may be a dict or a string such as
``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``; strings are read by a small
literal parser (:func:`parse_literal`), never ``eval``. A learning rate may be a number
or ``"lin_<number>"`` (linear decay to zero over the run, as in the Zoo).
"""

from __future__ import annotations

import ast
import inspect
import math
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import yaml

from rov_gym.datafile import read_yaml

ALGOS = ("ppo", "sac", "td3")
CONFIG_DIR = Path(__file__).resolve().parent
#: Keys of the Zoo layout that are not constructor arguments of the algorithm.
EXTRA_KEYS = (
    "n_timesteps",
    "policy",
    "n_envs",
    "normalize",
    "noise_type",
    "noise_std",
    "env_wrapper",
    "gamma_per_second",
)
#: The largest number of training envs (sub-envs of the batched env).
MAX_ENVS = 4096
#: Constructor arguments the training script sets itself.
_RESERVED = (
    "self",
    "policy",
    "env",
    "tensorboard_log",
    "verbose",
    "seed",
    "device",
    "_init_setup_model",
    "action_noise",
    "replay_buffer_class",
    "rollout_buffer_class",
)
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")


class HyperparameterError(ValueError):
    """A hyperparameter is unknown or has a value it cannot take."""


def algorithm_class(algo: str) -> type:
    """The stable-baselines3 class for ``algo`` (``"ppo"``, ``"sac"`` or ``"td3"``)."""
    from stable_baselines3 import PPO, SAC, TD3

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    if algo not in classes:
        raise HyperparameterError(f"unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
    return classes[algo]


def allowed_keys(algo: str) -> list[str]:
    """Every hyperparameter key ``algo`` accepts: its constructor's arguments and the Zoo extras."""
    params = inspect.signature(algorithm_class(algo).__init__).parameters
    extras = [k for k in EXTRA_KEYS if algo != "ppo" or k not in ("noise_type", "noise_std")]
    return sorted(set(params) - set(_RESERVED)) + extras


def parse_literal(text: str) -> Any:
    """Read a Python-literal string such as ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``.

    Allowed: numbers, strings, booleans, None, lists, tuples, dicts, ``dict(key=value)``
    calls and the activation names ``nn.<Name>`` / ``th.nn.<Name>`` / ``torch.nn.<Name>``
    (kept as the string ``"<Name>"``). Anything else raises :class:`HyperparameterError`.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise HyperparameterError(f"cannot parse {text!r}: {e.msg}") from e

    def visit(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = visit(node.operand)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise HyperparameterError(f"cannot negate {value!r} in {text!r}")
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, (ast.List, ast.Tuple)):
            return [visit(e) for e in node.elts]
        if isinstance(node, ast.Dict):
            return {visit(k): visit(v) for k, v in zip(node.keys, node.values, strict=True)}
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "dict"
        ):
            if node.args:
                raise HyperparameterError(f"dict(...) takes keyword arguments only in {text!r}")
            return {kw.arg: visit(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute):
            dotted = ast.unparse(node)
            prefix, _, name = dotted.rpartition(".")
            if prefix in ("nn", "th.nn", "torch.nn") and name in _ACTIVATIONS:
                return name
            raise HyperparameterError(
                f"{dotted!r} is not allowed in {text!r}; activations may be nn.<Name> with "
                f"Name one of {list(_ACTIVATIONS)}"
            )
        raise HyperparameterError(
            f"{ast.unparse(node)!r} is not allowed in {text!r} (only literals, dict(...) and nn.<Name>)"
        )

    return visit(tree.body)


def load_defaults(algo: str, env_id: str, config_file: str | Path | None = None) -> dict:
    """The hyperparameters of ``train/<algo>.yaml`` (or ``config_file``) for ``env_id``."""
    algorithm_class(algo)  # validates algo
    path = Path(config_file) if config_file else CONFIG_DIR / f"{algo}.yaml"
    data = read_yaml(path, HyperparameterError)
    if not isinstance(data, dict) or env_id not in data:
        known = sorted(data) if isinstance(data, dict) else []
        raise HyperparameterError(f"{path} has no entry for env {env_id!r} (entries: {known})")
    entry = data[env_id]
    if not isinstance(entry, dict):
        raise HyperparameterError(f"{path}: entry {env_id!r} must be a mapping")
    return dict(entry)


def parse_overrides(items: Sequence[str]) -> dict:
    """``["key=value", ...]`` from the command line; values are read as YAML scalars/lists."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise HyperparameterError(f"--hyperparams entries must be key=value, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as e:
            problem = getattr(e, "problem", None) or type(e).__name__
            raise HyperparameterError(
                f"cannot parse the value of {key!r}: {value!r} ({problem})"
            ) from None
    return out


def validate(algo: str, hyperparams: Mapping[str, Any]) -> dict:
    """Check keys and the values this module interprets; return a normalized copy.

    ``policy_kwargs`` and ``normalize`` become dicts, activation names stay strings.
    """
    allowed = allowed_keys(algo)
    unknown = sorted(set(hyperparams) - set(allowed))
    if unknown:
        raise HyperparameterError(
            f"unknown hyperparameter(s) {unknown} for {algo}; allowed: {sorted(allowed)}"
        )
    hp = dict(hyperparams)
    _check_finite(hp)
    for key in ("policy_kwargs", "normalize"):
        if isinstance(hp.get(key), str):
            hp[key] = parse_literal(hp[key])
    hp["policy_kwargs"] = _policy_kwargs(hp.get("policy_kwargs", {}))
    hp["normalize"] = _normalize(hp.get("normalize", False))
    n_envs = hp.get("n_envs", 1)
    if not isinstance(n_envs, int) or isinstance(n_envs, bool) or not 1 <= n_envs <= MAX_ENVS:
        raise HyperparameterError(f"n_envs must be an integer in [1, {MAX_ENVS}], got {n_envs!r}")
    hp["n_envs"] = n_envs
    _check_numbers(hp)
    if hp.get("env_wrapper") is not None:
        hp["env_wrapper"] = _wrapper_specs(hp["env_wrapper"])
    if hp.get("policy", "MlpPolicy") != "MlpPolicy":
        raise HyperparameterError(f"policy must be 'MlpPolicy', got {hp['policy']!r}")
    noise = hp.get("noise_type")
    if noise is not None and noise not in NOISE_TYPES:
        raise HyperparameterError(f"noise_type must be one of {list(NOISE_TYPES)}, got {noise!r}")
    if noise is not None and not _positive_number(hp.get("noise_std")):
        raise HyperparameterError(
            f"noise_std must be a positive number when noise_type is set, got {hp.get('noise_std')!r}"
        )
    for key in ("learning_rate", "clip_range"):
        if key in hp:
            schedule_value(key, hp[key])  # raises on a bad value
    return hp


def _policy_kwargs(pk: Any) -> dict:
    """``policy_kwargs`` as a dict (``None``: empty), its ``activation_fn`` a known name."""
    if pk is None:
        pk = {}
    if not isinstance(pk, dict):
        raise HyperparameterError(f"policy_kwargs must be a dict, got {pk!r}")
    act = pk.get("activation_fn")
    if act is not None:
        name = str(act).rpartition(".")[2]
        if name not in _ACTIVATIONS:
            raise HyperparameterError(f"activation_fn {act!r} is not one of {list(_ACTIVATIONS)}")
        pk = {**pk, "activation_fn": name}
    return pk


def _normalize(norm: Any) -> bool | dict:
    """``normalize``: true, false or a dict of :data:`NORMALIZE_KEYS`."""
    if isinstance(norm, dict):
        bad = sorted(set(norm) - set(NORMALIZE_KEYS))
        if bad:
            raise HyperparameterError(
                f"normalize has unknown keys {bad}; allowed: {list(NORMALIZE_KEYS)}"
            )
    elif not isinstance(norm, bool):
        raise HyperparameterError(f"normalize must be true, false or a dict, got {norm!r}")
    return norm


#: The fractions :func:`validate` checks, as (key, low, high, low_open): in ``(low, high]``
#: where ``low_open``, else in ``[low, high]``; ``None`` leaves SB3's default.
NUMBER_RANGES = (
    ("gamma", 0.0, 1.0, True),
    ("gamma_per_second", 0.0, 1.0, True),
    ("gae_lambda", 0.0, 1.0, False),
    ("tau", 0.0, 1.0, True),
    ("clip_range_vf", 0.0, 10.0, True),
)
#: The counts :func:`validate` checks, as (key, lowest): integers up to 1e9
#: (``gradient_steps`` may also be -1, SB3's "as many as the rollout's steps").
COUNT_RANGES = (
    ("batch_size", 1), ("n_steps", 1), ("n_epochs", 1), ("buffer_size", 1),
    ("learning_starts", 0), ("gradient_steps", 1), ("policy_delay", 1),
)  # fmt: skip


def _check_numbers(hp: Mapping[str, Any]) -> None:
    """The entries of :data:`NUMBER_RANGES` and :data:`COUNT_RANGES` that ``hp`` gives."""
    for key, lo, hi, lo_open in NUMBER_RANGES:
        if key in hp and hp[key] is not None:
            v = hp[key]
            bad = (
                not _positive_number(v)
                if lo_open
                else not (isinstance(v, (int, float)) and not isinstance(v, bool))
            )
            if bad or not (lo < v <= hi if lo_open else lo <= v <= hi):
                raise HyperparameterError(
                    f"{key} must be a number in {'(' if lo_open else '['}{lo}, {hi}], got {v!r}"
                )
    for key, lowest in COUNT_RANGES:
        if key in hp:
            v = hp[key]
            if key == "gradient_steps" and v == -1:
                continue
            if not isinstance(v, int) or isinstance(v, bool) or not lowest <= v <= 10**9:
                raise HyperparameterError(f"{key} must be an integer in [1, 1e9], got {v!r}")


def _wrapper_specs(wrappers: Any) -> list[dict]:
    """``env_wrapper`` (one entry or a list; ``Name``, ``{Name: kwargs}``, RL Zoo's
    ``rov_gym.wrappers.NameWrapper`` or ``{"name", "kwargs"}``) as ``[{"name", "kwargs"}]``."""
    from rov_gym.wrappers import TRANSFORMS

    if isinstance(wrappers, (str, dict)):
        wrappers = [wrappers]
    if not isinstance(wrappers, list):
        raise HyperparameterError(f"env_wrapper must be a list of wrappers, got {wrappers!r}")
    specs = []
    for w in wrappers:
        if isinstance(w, str):
            w = {w: {}}
        if isinstance(w, dict) and set(w) == {"name", "kwargs"}:
            w = {w["name"]: w["kwargs"]}  # the normalized form this function writes
        if not isinstance(w, dict) or len(w) != 1:
            raise HyperparameterError(
                f"each env_wrapper entry is 'rov_gym.wrappers.Name' or {{Name: {{kwargs}}}}, got {w!r}"
            )
        ((name, kwargs),) = w.items()
        # "TrimAction", or RL Zoo's import path "rov_gym.wrappers.TrimActionWrapper"
        short = str(name).rpartition(".")[2]
        if short.endswith("Wrapper") and short[: -len("Wrapper")] in TRANSFORMS:
            short = short[: -len("Wrapper")]
        if short not in TRANSFORMS:
            raise HyperparameterError(
                f"unknown env_wrapper {name!r}; known: {sorted(TRANSFORMS)} (rov_gym.wrappers)"
            )
        if kwargs is not None and not isinstance(kwargs, dict):
            raise HyperparameterError(f"env_wrapper {name!r}: kwargs must be a mapping")
        specs.append({"name": short, "kwargs": dict(kwargs or {})})
    return specs


def _check_finite(value: Any, where: str = "") -> None:
    """Refuse NaN and infinity anywhere in the hyperparameters (YAML reads ``.inf`` and
    ``.nan``): SB3 would start and fail mid-run, or train on NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        raise HyperparameterError(f"{where or 'a hyperparameter'} must be finite, got {value!r}")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{where}[{i}]")


def _positive_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


#: The hidden layers SB3 builds without ``net_arch``.
_DEFAULT_NET = {"ppo": [64, 64, 64, 64], "sac": [256, 256, 256, 256], "td3": [400, 300, 400, 300]}


def _hidden_units(algo: str, hp: Mapping[str, Any]) -> int:
    arch = (hp.get("policy_kwargs") or {}).get("net_arch")
    if arch is None:
        return sum(_DEFAULT_NET[algo])
    layers = [arch] if isinstance(arch, list) else list(arch.values())
    return sum(int(x) for layer in layers for x in layer if isinstance(x, int))


def memory_estimates(algo: str, hp: Mapping[str, Any], n_obs: int, n_act: int) -> list[tuple]:
    """What the run's largest arrays need, as ``(name, value, bytes, bytes per unit, what)``:
    PPO's rollout buffer (``n_steps`` x ``n_envs`` transitions), SAC's and TD3's replay
    buffer (``buffer_size`` transitions, float32 as SB3 stores them) and a minibatch
    through the networks (``batch_size``). Checked against the machine's memory before
    anything is built (:func:`rov_gym.train.training.check_memory_fits`)."""
    n_envs = int(hp.get("n_envs", 1))
    hidden = _hidden_units(algo, hp)
    out = []
    if algo == "ppo":
        n_steps = int(hp.get("n_steps", 2048))
        per = 4 * n_envs * (n_obs + n_act + 6)  # obs, actions, rewards, returns, values, ...
        what = f"the rollout buffer of n_steps x n_envs = {n_steps} x {n_envs} steps"
        out.append(("n_steps", n_steps, n_steps * per, per, what))
        batch = int(hp.get("batch_size", 64))
    else:
        size = int(hp.get("buffer_size", 1_000_000))
        rows = max(size // n_envs, 1) * n_envs
        obs_copies = 1 if hp.get("optimize_memory_usage") else 2
        per = 4 * (obs_copies * n_obs + n_act + 3)  # obs (and next obs), action, r, done, timeout
        what = f"the replay buffer of {rows} transitions ({per} bytes each)"
        out.append(("buffer_size", size, rows * per, per, what))
        batch = int(hp.get("batch_size", 256))
    # a minibatch and the activations of its forward and backward passes through the networks
    per = 4 * (2 * n_obs + n_act + 3 + 4 * hidden)
    out.append(("batch_size", batch, batch * per, per, "one minibatch through the networks"))
    return out


def _linear(initial: float, progress_remaining: float) -> float:
    return progress_remaining * initial


def schedule_value(key: str, value: Any) -> Any:
    """A number, or a linear schedule for ``"lin_<number>"`` (SB3 schedules take progress_remaining)."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            initial = float(value[4:])
        except ValueError as e:
            raise HyperparameterError(f"{key}: cannot read {value!r} as lin_<number>") from e
        if not (math.isfinite(initial) and initial > 0):
            raise HyperparameterError(f"{key}: {value!r} must start from a positive finite number")
        return partial(_linear, initial)
    if isinstance(value, str):  # YAML 1.1 reads 1e-3 (no dot) as a string
        try:
            value = float(value)
        except ValueError:
            pass
    if not _positive_number(value):
        raise HyperparameterError(
            f"{key} must be a positive number or 'lin_<number>', got {value!r}"
        )
    return float(value)


def policy_kwargs_for_sb3(policy_kwargs: Mapping[str, Any]) -> dict:
    """``policy_kwargs`` with the activation name turned into its ``torch.nn`` class."""
    import torch.nn as nn

    out = dict(policy_kwargs)
    if "activation_fn" in out:
        out["activation_fn"] = getattr(nn, out["activation_fn"])
    return out


def gamma_from_per_second(hp: Mapping[str, Any], control_period: float) -> dict:
    """``hp`` with ``gamma``, the discount per step, from ``gamma_per_second`` (the discount
    over one second of episode time) at the env's control period ``dt`` (s):
    ``gamma = gamma_per_second ** dt``. The learner discounts per step with one ``gamma``;
    with a randomized period (``randomize_loop``) ``dt`` is the env's ``control_period``,
    the range's low end, so that an episode at a longer period ``dt'`` is discounted
    ``gamma_per_second ** (dt / dt')`` per second of its own, a longer horizon in seconds
    (docs/training.md, "The loop as a training condition"). Without ``gamma_per_second``
    ``hp`` is returned as it is; with both, they must agree (else HyperparameterError)."""
    if hp.get("gamma_per_second") is None:
        return dict(hp)
    gamma = float(hp["gamma_per_second"]) ** float(control_period)
    given = hp.get("gamma")
    if given is not None and not math.isclose(float(given), gamma, rel_tol=1e-9):
        raise HyperparameterError(
            f"gamma {given} and gamma_per_second {hp['gamma_per_second']} disagree at the "
            f"env's control period {control_period:g} s (gamma_per_second ** dt = {gamma:.6g}): "
            "give one of them"
        )
    return {**hp, "gamma": gamma}
