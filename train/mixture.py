"""Training on a mixture of scenarios: a share of the sub-envs on each, one learner.

One PoseiBoT-Depth-v0 env holds one vehicle (one mass, one task weighting), so a learner
that must also drive the heavy vehicle cannot meet it in a randomized scenario: its
training envs must be several. ``rov-train --mix random-heavy:0.25`` gives a quarter of the
run's sub-envs (``n_envs``) to the scenario ``random-heavy`` and the rest to the run's own
env (``--scenario`` and ``--env-kwargs``). Each component is the batched env of its own
kwargs with the learner's transforms built for it (a ``from_env`` transform takes that
component's hover trim and loop, as the leaderboard rebuilds it for each scenario), and the
components are stepped side by side as one ``VecEnv`` (:class:`MixtureVecEnv`), under one
observation normalization.

The held-out evaluation that chooses ``best/`` scores the policy on the same seeds in
every component and combines the costs by their geometric mean (:func:`combined_cost`):
scale-free, as the classical agents' tuning score (:mod:`rov_gym.baselines.tune`), so that
the heavy vehicle's cost of about 15 does not drown the standard dive's 0.15.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


class MixtureError(ValueError):
    """A mixture that cannot be trained on (bad share, unknown scenario, too few envs)."""


@dataclass(frozen=True)
class Component:
    """One scenario of a training mixture.

    Attributes
    ----------
    scenario:
        The scenario's name (rov_gym.scenarios), or ``None`` for the run's own env.
    share:
        The fraction of the run's sub-envs that step it, in (0, 1).
    env_kwargs:
        The env's keyword arguments.
    """

    scenario: str | None
    share: float
    env_kwargs: Mapping[str, Any]

    def to_json(self) -> dict:
        return {"scenario": self.scenario, "share": self.share,
                "env_kwargs": dict(self.env_kwargs)}  # fmt: skip


def parse_mix(items: Sequence[str]) -> list[Component]:
    """``["random-heavy:0.25", ...]`` as components, each scenario's env kwargs included.

    Raises :class:`MixtureError` naming the item and what is allowed."""
    from rov_gym.scenarios import UnknownScenarioError, get_scenario

    out, seen = [], set()
    for item in items:
        name, sep, share_text = str(item).rpartition(":")
        if not sep or not name:
            raise MixtureError(f"--mix {item!r}: give SCENARIO:SHARE, e.g. random-heavy:0.25")
        try:
            share = float(share_text)
        except ValueError:
            raise MixtureError(f"--mix {item!r}: the share {share_text!r} is not a number "
                               "(a fraction of the sub-envs in (0, 1))") from None  # fmt: skip
        if not 0.0 < share < 1.0 or not math.isfinite(share):
            raise MixtureError(f"--mix {item!r}: the share must lie in (0, 1), got {share}")
        if name in seen:
            raise MixtureError(f"--mix names {name!r} twice")
        seen.add(name)
        try:
            kwargs = dict(get_scenario(name).env_kwargs)
        except UnknownScenarioError as e:
            raise MixtureError(f"--mix {item!r}: {e}") from None
        out.append(Component(name, share, kwargs))
    total = sum(c.share for c in out)
    if total >= 1.0:
        raise MixtureError(f"--mix: the shares add up to {total:g}; they must leave the run's "
                           "own env a share (their sum below 1)")  # fmt: skip
    return out


def components_from_json(entries: Sequence[Mapping[str, Any]]) -> list[Component]:
    """The components a run's ``config.json`` recorded (:meth:`Component.to_json`)."""
    return [Component(e.get("scenario"), float(e["share"]), dict(e["env_kwargs"]))
            for e in entries]  # fmt: skip


def split_envs(n_envs: int, shares: Sequence[float]) -> list[int]:
    """Sub-envs per component: ``round(share * n_envs)`` each for the mixed-in ones, the
    rest to the run's own env (first). Raises :class:`MixtureError` if one gets none."""
    counts = [int(round(s * n_envs)) for s in shares]
    own = n_envs - sum(counts)
    if own < 1 or min(counts, default=1) < 1:
        raise MixtureError(f"n_envs {n_envs} cannot give every component of the mixture a "
                           f"sub-env (shares {list(shares)}); raise n_envs or the shares")  # fmt: skip
    return [own, *counts]


def combined_cost(costs: Sequence[float]) -> float:
    """The geometric mean of the components' costs (each positive): the mixture's score."""
    costs = [float(c) for c in costs]
    if any(not c > 0.0 for c in costs):
        return float("inf") if any(math.isinf(c) for c in costs) else float(np.mean(costs))
    return float(math.exp(sum(math.log(c) for c in costs) / len(costs)))


#: Held-out seeds PD is scored on to weigh the components' rewards (:func:`reward_weights`).
WEIGHT_SEEDS = (900, 901, 902, 903, 904)
_WEIGHTS: dict[str, list[float]] = {}


def reward_weights(env_id: str, kwargs_list: Sequence[Mapping[str, Any]]) -> list[float]:
    """Each component's reward weight: PD's mean task cost on the run's own env over PD's
    cost on the component (:data:`WEIGHT_SEEDS`), 1 for the run's own env.

    The heavy vehicle's task costs about ten times the standard one's per step, so that
    unweighted its rewards would drive the value function and the policy gradient almost
    alone. Weighted, a component's return counts in units of what PD achieves on it: the
    gradient of the geometric mean that chooses ``best/`` (each cost's gradient over the
    cost), with PD's cost in place of the policy's. Deterministic (PD's episodes are), so
    a resumed run weighs as the first one did."""
    from rov_gym.scenarios import canonical_json

    key = canonical_json({"env_id": env_id, "kwargs": [dict(k) for k in kwargs_list]})
    if key not in _WEIGHTS:
        from rov_gym.train.evaluation import baseline_figures

        costs = []
        for kwargs in kwargs_list:
            pd = baseline_figures(env_id, kwargs, WEIGHT_SEEDS, ("pd",)).get("PD")
            if pd is None:
                raise MixtureError(f"PD cannot drive {env_id} with {dict(kwargs)}: a mixture's "
                                   "rewards are weighed by PD's cost on each component")  # fmt: skip
            costs.append(pd["cost"])
        _WEIGHTS[key] = [costs[0] / c for c in costs]
    return list(_WEIGHTS[key])


try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper
except ImportError:  # pragma: no cover - rov-train needs stable-baselines3
    VecEnv = VecEnvWrapper = object  # type: ignore[assignment, misc]


class RewardWeight(VecEnvWrapper):  # type: ignore[misc, valid-type]
    """A component's rewards multiplied by its weight (:func:`reward_weights`)."""

    def __init__(self, venv: Any, weight: float) -> None:
        super().__init__(venv)
        self.weight = float(weight)

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self) -> tuple:
        obs, reward, done, infos = self.venv.step_wait()
        return obs, (reward * self.weight).astype(np.float32), done, infos


class MixtureVecEnv(VecEnv):  # type: ignore[misc, valid-type]
    """Several ``VecEnv`` s of the same spaces stepped as one: sub-envs of ``venvs[0]``
    first, then ``venvs[1]``'s, and so on."""

    def __init__(self, venvs: Sequence[Any]) -> None:
        if not venvs:
            raise MixtureError("a mixture needs at least one VecEnv")
        first = venvs[0]
        for v in venvs[1:]:
            if v.observation_space.shape != first.observation_space.shape:
                raise MixtureError(
                    f"the mixture's envs observe {first.observation_space.shape} and "
                    f"{v.observation_space.shape}: every component needs the same transforms"
                )
            if v.action_space.shape != first.action_space.shape:
                raise MixtureError("the mixture's envs have different action spaces")
        self.venvs = list(venvs)
        self._bounds = np.cumsum([0] + [v.num_envs for v in self.venvs])
        super().__init__(int(self._bounds[-1]), first.observation_space, first.action_space)

    def _parts(self, indices: Any = None) -> list[tuple[Any, list[int]]]:
        """``(venv, its local indices)`` for each venv that ``indices`` touch."""
        wanted = range(self.num_envs) if indices is None else (
            [indices] if isinstance(indices, (int, np.integer)) else list(indices))  # fmt: skip
        out = []
        for k, v in enumerate(self.venvs):
            lo, hi = int(self._bounds[k]), int(self._bounds[k + 1])
            local = [int(i) - lo for i in wanted if lo <= int(i) < hi]
            if local:
                out.append((v, local))
        return out

    def reset(self) -> np.ndarray:
        return np.concatenate([v.reset() for v in self.venvs])

    def step_async(self, actions: np.ndarray) -> None:
        for k, v in enumerate(self.venvs):
            v.step_async(actions[self._bounds[k] : self._bounds[k + 1]])

    def step_wait(self) -> tuple:
        parts = [v.step_wait() for v in self.venvs]
        obs = np.concatenate([p[0] for p in parts])
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        infos = [i for p in parts for i in p[3]]
        return obs, rewards, dones, infos

    def close(self) -> None:
        for v in self.venvs:
            v.close()

    def seed(self, seed: Any = None) -> list:
        return [s for v in self.venvs for s in (v.seed(seed) or [])]

    def get_attr(self, attr_name: str, indices: Any = None) -> list:
        return [x for v, local in self._parts(indices) for x in v.get_attr(attr_name, local)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for v, local in self._parts(indices):
            v.set_attr(attr_name, value, local)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        return [x for v, local in self._parts(indices)
                for x in v.env_method(method_name, *args, indices=local, **kwargs)]  # fmt: skip

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list:
        return [x for v, local in self._parts(indices)
                for x in v.env_is_wrapped(wrapper_class, local)]  # fmt: skip

    def get_images(self) -> list:
        return [img for v in self.venvs for img in v.get_images()]
