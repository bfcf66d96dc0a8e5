"""Deterministic actions of a saved MLP policy in float64, the same for one row or a batch.

A learned agent acts through its torch policy in float32, and a float32 matrix product
over a batch rounds differently from one observation at a time (the BLAS kernel, its
blocking and its summation order depend on the batch size): the batched leaderboard
then agreed with the per-episode one only to about 1e-4. :class:`MLPActor` runs the
policy's deterministic action path instead, as a compiled loop in float64 that
computes every row alone, in one fixed order: a row's action is the same number
whatever batch it is in, so one-episode-at-a-time and batched evaluation give the same
figures, bit for bit (``tests/test_inference.py``). It is also cheaper than a torch call
for the small batches of the leaderboard.

The action path per algorithm (stable-baselines3's deterministic ``predict``):

- PPO: ``mlp_extractor.policy_net`` then ``action_net`` (the Gaussian's mean), clipped
  to the action space;
- SAC: ``actor.latent_pi`` then ``actor.mu`` then ``tanh`` (the squashed Gaussian's mode),
  rescaled from [-1, 1] to the action space;
- TD3: ``actor.mu`` (ending in ``tanh``), rescaled likewise.

Each layer is ``y = act(W x + b)``; :func:`mlp_actor` returns ``None`` for a policy
outside this shape (another features extractor, gSDE for SAC, an unknown module), which
then acts through torch.

:func:`actor_from_weights` builds the same actor from the saved tensors alone, without
torch or stable-baselines3: :func:`actor_layers` names, layer by layer, the tensors of
the action path that SB3 would build from the policy's ``net_arch`` and
``activation_fn``, so the leaderboard scores learned agents with numpy and numba only
(``tests/test_inference.py`` compares the two actors on the shipped agents).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numba import njit

#: Activation codes of the compiled forward pass, by torch.nn class name.
ACTIVATION_CODES = {
    "Identity": 0,
    "Tanh": 1,
    "ReLU": 2,
    "ELU": 3,
    "LeakyReLU": 4,
    "GELU": 5,
    "SiLU": 6,
    "Sigmoid": 7,
    "Softplus": 8,
}
_SQRT_HALF = math.sqrt(0.5)


@njit(cache=True, inline="always")
def _activate(code: int, x: float, a: float, b: float) -> float:
    """Activation ``code`` of ``x`` with its parameters ``a`` and ``b`` (torch's formulas:
    LeakyReLU slope ``a``; ELU ``alpha = a``; Softplus ``beta = a``, ``threshold = b``)."""
    if code == 1:
        return math.tanh(x)
    if code == 2:
        return x if x > 0.0 else (x if x != x else 0.0)  # NaN passes, as in torch
    if code == 3:
        return x if x > 0.0 else a * math.expm1(x)
    if code == 4:
        return x if x >= 0.0 else a * x
    if code == 5:
        return 0.5 * x * (1.0 + math.erf(x * _SQRT_HALF))
    if code == 6:
        return x / (1.0 + math.exp(-x))
    if code == 7:
        return 1.0 / (1.0 + math.exp(-x))
    if code == 8:
        return x if a * x > b else math.log1p(math.exp(a * x)) / a
    return x


@njit(cache=True)
def mlp_forward(x, flat, dims, acts, params, out):
    """``out[i] = f(x[i])`` for every row ``i``: the layers of ``flat`` one after another.

    ``dims`` holds the widths ``[n_in, h_1, ..., n_out]``; layer ``l`` is the transposed
    weight ``W_l^T`` (``dims[l] x dims[l + 1]``, row-major) then the bias ``b_l`` in
    ``flat``, and ``y_j = act_l((sum_m W_jm x_m) + b_j)`` with the sum taken in the
    order of ``m`` (``acts[l]`` an :data:`ACTIVATION_CODES` value, ``params[l]`` its two
    parameters). Each row is computed alone, in the same order, so it does not depend
    on the other rows; the loop over ``j`` inside the one over ``m`` lets the compiler
    use vector instructions without changing any sum.
    """
    n_layers = dims.shape[0] - 1
    width = 0
    for w in dims:
        width = max(width, w)
    src = np.empty(width)
    acc = np.empty(width)
    for i in range(x.shape[0]):
        for m in range(dims[0]):
            src[m] = x[i, m]
        at = 0
        for layer in range(n_layers):
            n_in = dims[layer]
            n_out = dims[layer + 1]
            w = flat[at : at + n_in * n_out].reshape((n_in, n_out))
            b = flat[at + n_in * n_out : at + n_in * n_out + n_out]
            for j in range(n_out):
                acc[j] = 0.0
            for m in range(n_in):
                xm = src[m]
                for j in range(n_out):
                    acc[j] += w[m, j] * xm
            code = acts[layer]
            pa = params[layer, 0]
            pb = params[layer, 1]
            for j in range(n_out):
                src[j] = _activate(code, acc[j] + b[j], pa, pb)
            at += n_in * n_out + n_out
        for j in range(dims[n_layers]):
            out[i, j] = src[j]


class MLPActor:
    """A policy's deterministic action path as float64 arrays (see the module docstring).

    Parameters
    ----------
    layers:
        ``(weight, bias, activation name, (a, b))`` per layer, in order.
    low, high:
        The action space's bounds.
    squash:
        True: the last activation gives [-1, 1], rescaled to ``[low, high]``
        (SB3's ``unscale_action``); False: the output is clipped to ``[low, high]``.
    """

    def __init__(self, layers: list, low: np.ndarray, high: np.ndarray, squash: bool) -> None:
        dims = [int(np.shape(layers[0][0])[1])]
        chunks = []
        for w, b, _, _ in layers:
            w = np.asarray(w, dtype=np.float64)
            if w.ndim != 2 or w.shape[1] != dims[-1] or np.shape(b) != (w.shape[0],):
                raise ValueError("the layers' shapes do not chain")
            dims.append(w.shape[0])
            chunks += [w.T.reshape(-1), np.asarray(b, dtype=np.float64)]
        self.flat = np.concatenate(chunks)
        self.dims = np.asarray(dims, dtype=np.int64)
        self.acts = np.asarray([ACTIVATION_CODES[a] for _, _, a, _ in layers], dtype=np.int64)
        self.params = np.asarray([p for _, _, _, p in layers], dtype=np.float64).reshape(-1, 2)
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        self.squash = bool(squash)

    @property
    def n_in(self) -> int:
        """Size of an observation row."""
        return int(self.dims[0])

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        """The actions (float64, ``(k, n_act)``) of the observation rows ``(k, n_in)``."""
        x = np.ascontiguousarray(observations, dtype=np.float64)
        out = np.empty((x.shape[0], int(self.dims[-1])))
        mlp_forward(x, self.flat, self.dims, self.acts, self.params, out)
        if self.squash:
            return self.low + 0.5 * (out + 1.0) * (self.high - self.low)
        return np.clip(out, self.low, self.high)


def _layers_of(modules: list) -> list | None:
    """``(W, b, activation, params)`` per Linear of ``modules`` (Linear, then at most one
    activation each), or None if another module appears."""
    layers: list = []
    for mod in modules:
        name = type(mod).__name__
        if name == "Linear":
            bias = mod.bias.detach().double().numpy() if mod.bias is not None else None
            w = mod.weight.detach().double().numpy()
            layers.append([w, np.zeros(w.shape[0]) if bias is None else bias, "Identity", (0, 0)])
        elif name in ACTIVATION_CODES and layers and layers[-1][2] == "Identity":
            params = (0.0, 0.0)
            if name == "LeakyReLU":
                params = (float(mod.negative_slope), 0.0)
            elif name == "ELU":
                params = (float(mod.alpha), 0.0)
            elif name == "Softplus":
                params = (float(mod.beta), float(mod.threshold))
            elif name == "GELU" and getattr(mod, "approximate", "none") != "none":
                return None
            layers[-1][2], layers[-1][3] = name, params
        elif name == "Identity":
            continue
        else:
            return None
    return [tuple(x) for x in layers] or None


#: The stable-baselines3 policy class of each algorithm that :func:`mlp_actor` reads.
_POLICY_CLASS = {"ppo": "ActorCriticPolicy", "sac": "SACPolicy", "td3": "TD3Policy"}


def mlp_actor(algo: str, policy: Any) -> MLPActor | None:
    """The :class:`MLPActor` of a stable-baselines3 ``policy`` of ``algo`` ("ppo", "sac",
    "td3"), or None where the policy is not a plain MLP on a flat observation."""
    # only the plain SB3 policies: a subclass (a recurrent policy's LSTM, a stand-in) may
    # act on more than the layers read here
    if type(policy).__name__ != _POLICY_CLASS.get(algo):
        return None
    space = policy.action_space
    if not hasattr(space, "low") or len(getattr(policy.observation_space, "shape", ())) != 1:
        return None
    if algo == "ppo":
        extractor = getattr(policy, "pi_features_extractor", policy.features_extractor)
        if type(extractor).__name__ != "FlattenExtractor" or policy.squash_output:
            return None
        layers = _layers_of([*policy.mlp_extractor.policy_net, policy.action_net])
        squash = False
    elif algo in ("sac", "td3"):
        actor = policy.actor
        if type(actor.features_extractor).__name__ != "FlattenExtractor":
            return None
        if algo == "sac":
            if getattr(actor, "use_sde", False):
                return None
            layers = _layers_of([*actor.latent_pi, actor.mu])
            if layers is not None:
                if layers[-1][2] != "Identity":
                    return None
                w, b, _, _ = layers[-1]
                layers[-1] = (w, b, "Tanh", (0.0, 0.0))
        else:
            layers = _layers_of(list(actor.mu))
            if layers is not None and layers[-1][2] != "Tanh":
                return None
        squash = True
    else:
        return None
    if layers is None:
        return None
    return MLPActor(layers, space.low, space.high, squash)


#: stable-baselines3's activation of each algorithm's MlpPolicy when none is saved.
DEFAULT_ACTIVATION = {"ppo": "Tanh", "sac": "ReLU", "td3": "ReLU"}
#: The parameters ``(a, b)`` of :func:`_activate` for torch.nn's default instances, which
#: SB3 builds (``activation_fn()``): LeakyReLU's slope, ELU's alpha, Softplus's beta and
#: threshold; every other activation has none.
DEFAULT_ACTIVATION_PARAMS = {"LeakyReLU": (0.01, 0.0), "ELU": (1.0, 0.0), "Softplus": (1.0, 20.0)}


def actor_layers(
    algo: str, n_obs: int, n_act: int, hidden: Sequence[int], activation: str
) -> list[tuple[str, tuple[int, int], str]]:
    """The action path of an SB3 MLP policy as ``(name, (n_out, n_in), activation)`` per
    layer: its weight is the tensor ``name + ".weight"`` and its bias ``name + ".bias"``
    in the policy's ``state_dict``.

    Parameters
    ----------
    algo
        ``"ppo"``, ``"sac"`` or ``"td3"``.
    n_obs, n_act
        Sizes of an observation and of an action.
    hidden
        The actor's hidden layer sizes (``net_arch``'s ``pi``).
    activation
        A torch.nn class name of :data:`ACTIVATION_CODES` (``activation_fn``).
    """
    if algo not in DEFAULT_ACTIVATION:
        raise ValueError(f"algo must be one of {list(DEFAULT_ACTIVATION)}, got {algo!r}")
    if activation not in ACTIVATION_CODES:
        raise ValueError(
            f"activation must be one of {sorted(ACTIVATION_CODES)}, got {activation!r}"
        )
    # create_mlp: Linear, activation, Linear, activation, ...: Linear k at index 2k
    prefix = {"ppo": "mlp_extractor.policy_net", "sac": "actor.latent_pi", "td3": "actor.mu"}
    sizes = [int(n_obs), *(int(h) for h in hidden)]
    out = [(f"{prefix[algo]}.{2 * k}", (sizes[k + 1], sizes[k]), activation)
           for k in range(len(sizes) - 1)]  # fmt: skip
    last = (int(n_act), sizes[-1])
    if algo == "ppo":  # the Gaussian's mean, clipped to the action space
        out.append(("action_net", last, "Identity"))
    elif algo == "sac":  # the squashed Gaussian's mode: tanh of the mean
        out.append(("actor.mu", last, "Tanh"))
    else:  # create_mlp(..., squash_output=True) ends in Tanh
        out.append((f"{prefix[algo]}.{2 * (len(sizes) - 1)}", last, "Tanh"))
    return out


def actor_from_weights(
    algo: str,
    n_obs: int,
    hidden: Sequence[int],
    activation: str,
    weights: Mapping[str, np.ndarray],
    low: np.ndarray,
    high: np.ndarray,
) -> MLPActor:
    """The :class:`MLPActor` of a saved policy, from its tensors alone (no torch).

    ``weights`` are the policy's ``state_dict`` tensors as float32 arrays, already
    checked (names, shapes, finite: :func:`rov_gym.train.agent_checks.check_tensors`);
    ``n_obs``, ``hidden`` and ``activation`` as for :func:`actor_layers`; ``low`` and
    ``high`` the action space's bounds. The float32 numbers widen to float64 exactly as
    :func:`mlp_actor` widens the torch policy's, so both actors give the same actions
    bit for bit.
    """
    n_act = int(np.shape(low)[0])
    layers = []
    for name, shape, act in actor_layers(algo, n_obs, n_act, hidden, activation):
        w = np.asarray(weights[f"{name}.weight"], dtype=np.float32).astype(np.float64)
        b = np.asarray(weights[f"{name}.bias"], dtype=np.float32).astype(np.float64)
        if w.shape != shape or b.shape != (shape[0],):
            raise ValueError(
                f"tensor {name!r} has shape {w.shape} and bias {b.shape}, expected {shape}"
            )
        layers.append((w, b, act, DEFAULT_ACTIVATION_PARAMS.get(act, (0.0, 0.0))))
    return MLPActor(layers, low, high, squash=algo != "ppo")
