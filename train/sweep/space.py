"""The search-space language of ``rov-sweep``: a YAML file's entries as typed parameters.

:func:`load_search_space` reads and checks a file (``train/<algo>_search.yaml``, format in
its docstring); :class:`SearchSpace` maps the values Tune samples to rov-train
hyperparameters and back.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from rov_gym.datafile import mapping_entry, read_yaml
from rov_gym.train.sweep.layout import (
    SweepError,
)

DEFAULT_ENV = "PoseiBoT-Depth-v0"
#: Where the search spaces (and the algorithms' YAML files) live: ``train/``.
CONFIG_DIR = Path(__file__).resolve().parent.parent
#: The distributions a search-space entry may name.
DISTRIBUTIONS = ("loguniform", "uniform", "int", "logint", "choice")
#: The keys of a search-space file's entry for an env id.
ENTRY_KEYS = ("base", "fixed", "space", "start")
#: Hyperparameters whose entries a dotted name may set (``policy_kwargs.net_arch``).
MAPPING_KEYS = ("policy_kwargs", "normalize")
#: Hyperparameters the sweep sets itself.
NOT_SEARCHED = ("n_timesteps", "policy")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)?$")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _primitive(v: Any) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def _label(value: Any) -> Any:
    """The categorical value Tune and Optuna see: the value itself, or its JSON text for
    lists and mappings (Optuna's categorical choices must be plain scalars)."""
    return value if _primitive(value) else json.dumps(value, sort_keys=True)


@dataclass(frozen=True)
class Param:
    """One searched entry of a search space.

    ``targets`` are the hyperparameters it sets: one key (``learning_rate``), a key inside
    a mapping hyperparameter (``policy_kwargs.net_arch``) or, for a comma-joined name such
    as ``train_freq,gradient_steps``, several at once (each choice then lists their values
    in that order). ``kind`` is one of :data:`DISTRIBUTIONS`; ``args`` holds ``(low,
    high)`` or the choices.
    """

    name: str
    targets: tuple
    kind: str
    args: tuple

    def domain(self) -> Any:
        """The Ray Tune domain (``tune.loguniform(...)``, ``tune.choice(...)``, ...)."""
        from ray import tune

        lo, hi = (self.args + (None, None))[:2]
        if self.kind == "loguniform":
            return tune.loguniform(lo, hi)
        if self.kind == "uniform":
            return tune.uniform(lo, hi)
        if self.kind == "int":
            return tune.randint(lo, hi + 1)  # Tune's upper bound is exclusive
        if self.kind == "logint":
            return tune.lograndint(lo, hi + 1)
        return tune.choice([_label(c) for c in self.args])

    def decode(self, sampled: Any) -> Any:
        """The value of a Tune sample (a choice's label back to its value)."""
        if self.kind != "choice":
            return int(sampled) if self.kind in ("int", "logint") else float(sampled)
        for c in self.args:
            if _label(c) == sampled:
                return c
        raise SweepError(f"{self.name}: {sampled!r} is not one of its choices {list(self.args)}")

    def encode(self, value: Any) -> Any:
        """The Tune sample of ``value`` (the inverse of :meth:`decode`)."""
        return _label(value) if self.kind == "choice" else value

    def contains(self, value: Any) -> bool:
        """Whether ``value`` is one this entry can take."""
        if self.kind == "choice":
            return any(_label(c) == _label(value) and type(c) is type(value) for c in self.args)
        lo, hi = self.args
        if self.kind in ("int", "logint"):
            return _is_int(value) and lo <= value <= hi
        return _is_number(value) and lo <= value <= hi

    def examples(self) -> list:
        """Values to check the base hyperparameters with: the bounds, or every choice."""
        return list(self.args)

    def assignments(self, value: Any) -> list[tuple[str, Any]]:
        """``(target, value)`` pairs that ``value`` of this entry sets."""
        if len(self.targets) == 1:
            return [(self.targets[0], value)]
        return list(zip(self.targets, value))

    def to_json(self) -> dict:
        return {"name": self.name, "targets": list(self.targets), "kind": self.kind,
                "args": list(self.args)}  # fmt: skip

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Param:
        return cls(d["name"], tuple(d["targets"]), d["kind"], tuple(d["args"]))


def _assign(hp: dict, target: str, value: Any) -> None:
    """Set ``target`` (a key, or ``parent.key`` inside a mapping hyperparameter) in ``hp``."""
    from rov_gym.train.hyperparams import parse_literal

    if "." not in target:
        hp[target] = value
        return
    parent, key = target.split(".")
    sub = hp.get(parent)
    if isinstance(sub, str):
        sub = parse_literal(sub)
    hp[parent] = {**(sub if isinstance(sub, dict) else {}), key: value}


def _parsed(hp: Mapping[str, Any]) -> dict:
    """``hp`` with ``policy_kwargs`` and ``normalize`` strings read as mappings (the raw
    form otherwise kept: what ``best.yaml`` and ``rov-train --config`` read back)."""
    from rov_gym.train.hyperparams import parse_literal

    out = dict(hp)
    for key in MAPPING_KEYS:
        if isinstance(out.get(key), str):
            out[key] = parse_literal(out[key])
    return out


@dataclass(frozen=True)
class SearchSpace:
    """A parsed, validated search space (:func:`load_search_space`).

    ``base`` holds the hyperparameters every trial starts from (the algorithm's YAML entry
    with ``fixed`` applied), ``params`` the searched entries in file order, ``start`` the
    points evaluated first (by parameter name, decoded values).
    """

    source: str
    algo: str
    env_id: str
    base: dict
    params: tuple
    start: tuple = ()

    def hyperparameters(self, sampled: Mapping[str, Any], timesteps: int | None = None) -> dict:
        """The raw hyperparameters of one trial (``sampled``: Tune's values by name)."""
        hp = json.loads(json.dumps(self.base))
        for p in self.params:
            for target, value in p.assignments(p.decode(sampled[p.name])):
                _assign(hp, target, value)
        if timesteps is not None:
            hp["n_timesteps"] = int(timesteps)
        return hp

    def searched(self, sampled: Mapping[str, Any]) -> dict:
        """The searched values of one trial, decoded, by parameter name."""
        return {p.name: p.decode(sampled[p.name]) for p in self.params}

    def tune_space(self) -> dict:
        """The ``param_space`` of the Tuner."""
        return {p.name: p.domain() for p in self.params}

    def points(self) -> list[dict]:
        """The start points in Tune's encoding (``OptunaSearch(points_to_evaluate=...)``)."""
        by_name = {p.name: p for p in self.params}
        return [{k: by_name[k].encode(v) for k, v in pt.items()} for pt in self.start]

    def to_json(self) -> dict:
        return {"source": self.source, "algo": self.algo, "env_id": self.env_id,
                "base": self.base, "params": [p.to_json() for p in self.params],
                "start": list(self.start)}  # fmt: skip

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> SearchSpace:
        return cls(d["source"], d["algo"], d["env_id"], dict(d["base"]),
                   tuple(Param.from_json(p) for p in d["params"]), tuple(d["start"]))  # fmt: skip


def _check_target(where: str, algo: str, target: str, allowed: Sequence[str]) -> None:
    from rov_gym.train.hyperparams import NORMALIZE_KEYS

    if not _NAME.match(target):
        raise SweepError(
            f"{where}: {target!r} is not a hyperparameter name (a key such as learning_rate, "
            f"or {' / '.join(k + '.<key>' for k in MAPPING_KEYS)})"
        )
    head, _, sub = target.partition(".")
    if head in NOT_SEARCHED:
        raise SweepError(f"{where}: {head} is set by the sweep itself (--timesteps), not searched")
    if head not in allowed:
        raise SweepError(
            f"{where}: {head!r} is not a hyperparameter of {algo}; allowed: {sorted(allowed)}"
        )
    if sub and head not in MAPPING_KEYS:
        raise SweepError(
            f"{where}: {target!r}: only {list(MAPPING_KEYS)} take a dotted key, not {head!r}"
        )
    if head == "normalize" and sub and sub not in NORMALIZE_KEYS:
        raise SweepError(f"{where}: normalize.{sub}: allowed keys are {list(NORMALIZE_KEYS)}")


def _parse_param(where: str, algo: str, name: Any, spec: Any, allowed: Sequence[str]) -> Param:
    at = f"{where}: space.{name}"
    if not isinstance(name, str):
        raise SweepError(f"{at}: a parameter name must be a string, got {name!r}")
    targets = tuple(t.strip() for t in name.split(","))
    for t in targets:
        _check_target(at, algo, t, allowed)
    if len(set(targets)) != len(targets):
        raise SweepError(f"{at}: a hyperparameter appears twice in the name")
    if not isinstance(spec, dict) or len(spec) != 1:
        raise SweepError(
            f"{at}: must be a mapping with one distribution, {{KIND: ARGS}} with KIND one of "
            f"{list(DISTRIBUTIONS)}, got {spec!r}"
        )
    ((kind, args),) = spec.items()
    if kind not in DISTRIBUTIONS:
        raise SweepError(
            f"{at}: unknown distribution {kind!r}; choose one of {list(DISTRIBUTIONS)}"
        )
    if len(targets) > 1 and kind != "choice":
        raise SweepError(
            f"{at}: several hyperparameters at once take a choice of value lists, not {kind}"
        )
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise SweepError(f"{at}: choice needs a non-empty list of values, got {args!r}")
        if len(targets) > 1:
            for c in args:
                if not isinstance(c, list) or len(c) != len(targets):
                    raise SweepError(
                        f"{at}: each choice must list {len(targets)} values (for "
                        f"{', '.join(targets)}), got {c!r}"
                    )
        labels = [_label(c) for c in args]
        if len(set(map(repr, labels))) != len(labels):
            raise SweepError(f"{at}: the choices must be distinct, got {args!r}")
        return Param(name, targets, kind, tuple(args))
    ok = isinstance(args, list) and len(args) == 2
    if kind in ("int", "logint"):
        ok = ok and all(_is_int(a) for a in args) and args[0] <= args[1]
        ok = ok and (kind == "int" or args[0] >= 1)
        need = "[low, high] integers, low <= high" + (", low >= 1" if kind == "logint" else "")
    else:
        ok = ok and all(_is_number(a) for a in args) and args[0] < args[1]
        ok = ok and (kind == "uniform" or args[0] > 0)
        need = "[low, high] numbers, low < high" + (", low > 0" if kind == "loguniform" else "")
    if not ok:
        raise SweepError(f"{at}: {kind} needs {need}, got {args!r}")
    return Param(name, targets, kind, (args[0], args[1]))


def default_search_space_file(algo: str) -> Path:
    """``train/<algo>_search.yaml``."""
    return CONFIG_DIR / f"{algo}_search.yaml"


def load_search_space(
    algo: str, env_id: str = DEFAULT_ENV, path: str | os.PathLike | None = None
) -> SearchSpace:
    """Read and validate a search-space file (data only: ``yaml.safe_load``).

    The file maps an env id to an entry with these keys (docs/scale.md)::

        PoseiBoT-Depth-v0:
          base: sac.yaml            # optional: the hyperparameter file (default train/<algo>.yaml)
          fixed:                    # optional: set for every trial
            learning_starts: 5000
          space:                    # required: NAME: {KIND: ARGS}
            learning_rate: {loguniform: [1.0e-4, 3.0e-3]}
            batch_size: {choice: [64, 128, 256]}
            train_freq,gradient_steps: {choice: [[1, 1], [8, 8], [8, 2]]}
            policy_kwargs.net_arch: {choice: [[64, 64], [128, 128]]}
          start:                    # optional: points evaluated first
            - {learning_rate: 7.3e-4, batch_size: 256, ...}

    KIND is one of :data:`DISTRIBUTIONS`: ``loguniform``/``uniform: [low, high]``,
    ``int``/``logint: [low, high]`` (inclusive), ``choice: [v1, v2, ...]`` (any YAML
    values: numbers, strings, null, lists, mappings). A name is a hyperparameter of the
    algorithm, a key inside ``policy_kwargs`` or ``normalize`` (dotted), or several
    hyperparameters joined by commas, chosen together.

    Every entry is checked, and every bound and choice applied to the base hyperparameters
    must pass :func:`rov_gym.train.hyperparams.validate`.

    Raises
    ------
    SweepError
        Naming the file, the key and what is allowed.
    """

    path = Path(path) if path is not None else default_search_space_file(algo)
    where = str(path)
    entry = mapping_entry(read_yaml(path, SweepError), env_id, where, SweepError, ENTRY_KEYS)
    bad = sorted(set(map(str, entry)) - set(ENTRY_KEYS))
    if bad:
        raise SweepError(
            f"{where}: unknown key(s) {bad} in {env_id!r}; allowed: {list(ENTRY_KEYS)}"
        )
    base, fixed, allowed = _base(where, path, algo, env_id, entry)
    params = _space(where, algo, entry.get("space"), fixed, allowed)
    result = SearchSpace(where, algo, env_id, base, tuple(params))
    _check_examples(where, result)
    start = _start(where, result, entry.get("start") or [])
    return replace(result, start=tuple(dict(pt) for pt in start))


def _base(where: str, path: Path, algo: str, env_id: str, entry: dict) -> tuple[dict, dict, list]:
    """The entry's ``base`` hyperparameters with its ``fixed`` ones set, checked whole, the
    ``fixed`` mapping and the keys ``algo`` accepts."""
    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.hyperparams import HyperparameterError

    base_file = entry.get("base")
    if base_file is not None and not isinstance(base_file, str):
        raise SweepError(
            f"{where}: base must be the path of a hyperparameter file, got {base_file!r}"
        )
    base_path = (path.parent / base_file) if base_file else None
    try:
        base = _parsed(hpmod.load_defaults(algo, env_id, base_path))
    except HyperparameterError as e:
        raise SweepError(f"{where}: base: {e}") from None
    allowed = hpmod.allowed_keys(algo)
    fixed = entry.get("fixed") or {}
    if not isinstance(fixed, dict):
        raise SweepError(f"{where}: fixed must be a mapping of hyperparameters, got {fixed!r}")
    for key, value in fixed.items():
        _check_target(f"{where}: fixed.{key}", algo, str(key), allowed)
        _assign(base, str(key), value)
    base = _parsed(base)
    try:
        hpmod.validate(algo, base)
    except HyperparameterError as e:
        raise SweepError(f"{where}: fixed: the base hyperparameters are refused: {e}") from None
    return base, fixed, allowed


def _space(where: str, algo: str, space: Any, fixed: dict, allowed: Any) -> list[Param]:
    """The entry's ``space``: its parameters, each hyperparameter set by one of them only
    and by none of ``fixed``."""
    if not isinstance(space, dict) or not space:
        raise SweepError(
            f"{where}: space must be a non-empty mapping NAME: {{KIND: ARGS}}, KIND one of "
            f"{list(DISTRIBUTIONS)}"
        )
    params = [_parse_param(where, algo, name, spec, allowed) for name, spec in space.items()]
    seen: dict[str, str] = {}
    for p in params:
        for t in p.targets:
            head = t.partition(".")[0]
            for other, owner in seen.items():
                if t == other or (head == other) or (other.partition(".")[0] == t):
                    raise SweepError(
                        f"{where}: space.{p.name}: {t} is also set by space.{owner}; set it once"
                    )
            if t in fixed or any(str(f).partition(".")[0] == t for f in fixed):
                raise SweepError(
                    f"{where}: space.{p.name}: {t} is also in fixed; leave it in one place"
                )
            seen[t] = p.name
    return params


def _check_examples(where: str, result: SearchSpace) -> None:
    """Every bound and choice of each parameter, the others at their first example, applied
    to the base hyperparameters: each must pass :func:`rov_gym.train.hyperparams.validate`."""
    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.hyperparams import HyperparameterError

    params = result.params
    for p in params:
        for value in p.examples():
            sampled = {q.name: q.encode(q.examples()[0]) for q in params}
            sampled[p.name] = p.encode(value)
            try:
                hpmod.validate(result.algo, result.hyperparameters(sampled))
            except (HyperparameterError, TypeError, ValueError) as e:
                raise SweepError(
                    f"{where}: space.{p.name}: the value {value!r} is refused: {e}"
                ) from None


def _start(where: str, result: SearchSpace, start: Any) -> list[dict]:
    """The entry's ``start`` points: each gives every parameter once, within its range, and
    its hyperparameters pass :func:`rov_gym.train.hyperparams.validate`."""
    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.hyperparams import HyperparameterError

    if not isinstance(start, list) or not all(isinstance(pt, dict) for pt in start):
        raise SweepError(f"{where}: start must be a list of mappings NAME: value, got {start!r}")
    names = [p.name for p in result.params]
    by_name = {p.name: p for p in result.params}
    for i, pt in enumerate(start):
        missing = [n for n in names if n not in pt]
        extra = sorted(set(map(str, pt)) - set(names))
        if missing or extra:
            raise SweepError(
                f"{where}: start[{i}] must give every parameter of space once: "
                f"missing {missing}, unknown {extra}"
            )
        for n, v in pt.items():
            if not by_name[n].contains(v):
                raise SweepError(
                    f"{where}: start[{i}].{n}: {v!r} is not in its {by_name[n].kind} "
                    f"{list(by_name[n].args)}"
                )
        try:
            hpmod.validate(result.algo, result.hyperparameters(
                {n: by_name[n].encode(v) for n, v in pt.items()}))  # fmt: skip
        except (HyperparameterError, TypeError, ValueError) as e:
            raise SweepError(f"{where}: start[{i}]: refused: {e}") from None
    return start


# ----------------------------------------------------------------------- Ray
