"""``rov-sweep``: hyperparameter search for ``rov-train`` on Ray Tune (Optuna's TPE, ASHA).

Examples
--------
::

    rov-sweep --algo sac --trials 12 --timesteps 150000 --out sweeps/sac
    rov-sweep --algo td3 --trials 8 --timesteps 100000 --scenario current --workers 2 \\
        --out sweeps/td3-current
    rov-sweep --resume sweeps/sac                  # continue an interrupted sweep
    rov-train --algo sac --config sweeps/sac/best.yaml --timesteps 300000 --out runs/sac

Each trial is one ``rov-train`` run (:func:`rov_gym.train.training.run`) in
``OUT/trials/<trial_id>/``, with the hyperparameters of ``train/<algo>.yaml`` and the
values Optuna's TPE sampler suggests from the search space ``train/<algo>_search.yaml``
(or ``--search-space FILE``; the format is :func:`load_search_space`'s). Every periodic
evaluation the run computes (the task cost on the held-out seeds, lower is better) is
reported to Ray Tune, whose ASHA scheduler (or the median stopping rule) stops the trials
that fall behind. The sweep writes::

    OUT/
      sweep.json            the sweep's settings (what --resume continues)
      trials.md/.csv/.json  every trial: its hyperparameters, its curve of (timesteps, cost),
                            its score, its state and why it stopped (completed, stopped by
                            the scheduler, failed with its traceback)
      best.yaml             the best trial's hyperparameters in the layout of
                            train/<algo>.yaml, for rov-train --config best.yaml
      trials/<trial_id>/    each trial's rov-train run folder (best/, evaluations.json, ...)
      tune/                 Ray Tune's experiment state (Tuner.restore reads it)

The tables and ``best.yaml`` are rewritten (atomically) after every evaluation and every
finished trial, so that a sweep killed at any moment leaves them readable;
``--resume OUT`` continues it through ``Tuner.restore``. A trial whose worker process or
node dies is retried (``FailureConfig(max_failures=--max-failures)``) and continues from
its last rov-train checkpoint if its folder has one; a trial that raises is recorded as
failed with its traceback, and the sweep goes on. docs/scale.md has the details.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import re
import socket
import sys
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write_json, atomic_write_text
from rov_gym.cli_args import UsageError, exit_usage
from rov_gym.outputs import OutputError, check_output_dir, is_run, read_marker, write_marker
from rov_gym.ray_backend import EXTRA

PROG = "rov-sweep"
DEFAULT_ENV = "PoseiBoT-Depth-v0"
#: Where the search spaces (and the algorithms' YAML files) live.
CONFIG_DIR = Path(__file__).resolve().parent
#: The distributions a search-space entry may name.
DISTRIBUTIONS = ("loguniform", "uniform", "int", "logint", "choice")
#: The keys of a search-space file's entry for an env id.
ENTRY_KEYS = ("base", "fixed", "space", "start")
#: Hyperparameters whose entries a dotted name may set (``policy_kwargs.net_arch``).
MAPPING_KEYS = ("policy_kwargs", "normalize")
#: Hyperparameters the sweep sets itself.
NOT_SEARCHED = ("n_timesteps", "policy")
SCHEDULERS = ("asha", "median", "none")
#: What the scheduler and the sampler minimise: the best evaluation cost of the run so far,
#: that is the cost of its ``best/`` agent.
SCORE = "best_cost"
SETTINGS_FILE = "sweep.json"
TABLE = "trials"
TRIALS_DIR = "trials"
TUNE_DIR = "tune"
BEST_FILE = "best.yaml"
#: States of trials that are neither ranked nor candidates for best.yaml.
UNRANKED = ("failed", "lost")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)?$")


class SweepError(ValueError):
    """A sweep cannot start with the settings given; the message names what and why."""


# ----------------------------------------------------------------------- search space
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
    import yaml

    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.hyperparams import HyperparameterError

    path = Path(path) if path is not None else default_search_space_file(algo)
    where = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SweepError(f"cannot read the search space {where}: {e.strerror or e}") from None
    except yaml.YAMLError as e:
        raise SweepError(f"{where} is not valid YAML: {e}") from None
    if not isinstance(data, dict) or env_id not in data:
        known = sorted(data) if isinstance(data, dict) else []
        raise SweepError(f"{where} has no entry for env {env_id!r} (entries: {known})")
    entry = data[env_id]
    if not isinstance(entry, dict):
        raise SweepError(f"{where}: the entry {env_id!r} must be a mapping of {list(ENTRY_KEYS)}")
    bad = sorted(set(map(str, entry)) - set(ENTRY_KEYS))
    if bad:
        raise SweepError(
            f"{where}: unknown key(s) {bad} in {env_id!r}; allowed: {list(ENTRY_KEYS)}"
        )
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
    space = entry.get("space")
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
    result = SearchSpace(where, algo, env_id, base, tuple(params))
    for p in params:
        for value in p.examples():
            sampled = {q.name: q.encode(q.examples()[0]) for q in params}
            sampled[p.name] = p.encode(value)
            try:
                hpmod.validate(algo, result.hyperparameters(sampled))
            except (HyperparameterError, TypeError, ValueError) as e:
                raise SweepError(
                    f"{where}: space.{p.name}: the value {value!r} is refused: {e}"
                ) from None
    start = entry.get("start") or []
    if not isinstance(start, list) or not all(isinstance(pt, dict) for pt in start):
        raise SweepError(f"{where}: start must be a list of mappings NAME: value, got {start!r}")
    names = [p.name for p in params]
    by_name = {p.name: p for p in params}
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
            hpmod.validate(algo, result.hyperparameters(
                {n: by_name[n].encode(v) for n, v in pt.items()}))  # fmt: skip
        except (HyperparameterError, TypeError, ValueError) as e:
            raise SweepError(f"{where}: start[{i}]: refused: {e}") from None
    return replace(result, start=tuple(dict(pt) for pt in start))


# ----------------------------------------------------------------------- Ray
def require_tune() -> Any:
    """Import Ray Tune and Optuna, or raise :class:`UsageError` naming the extra."""
    try:
        import optuna  # noqa: F401
        import ray
        from ray import tune  # noqa: F401
        from ray.tune.search.optuna import OptunaSearch  # noqa: F401
    except ImportError as e:
        missing = getattr(e, "name", None) or "ray[tune]"
        raise UsageError(
            f"{PROG} needs Ray Tune and Optuna ({missing} is not installed or not importable): "
            f"pip install 'rov-gym[{EXTRA}]'"
        ) from None
    return ray


# ----------------------------------------------------------------------- one trial
class _Reporter:
    """Sends the rows of a run's ``evaluations.json`` to Tune as they appear."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.sent: set[int] = set()
        self.best = math.inf
        self.stamp = self._stamp()
        self.worker = f"{socket.gethostname()}:{os.getpid()}"

    def _stamp(self) -> tuple | None:
        try:
            st = self.path.stat()
        except OSError:
            return None
        return (st.st_mtime_ns, st.st_size)

    def _rows(self) -> list[dict]:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return []

    def metrics(self, row: Mapping[str, Any], finished: bool) -> dict:
        self.best = min(self.best, float(row["cost"]))
        return {
            "timesteps": int(row["timesteps"]),
            "cost": float(row["cost"]),
            SCORE: self.best,
            "mse_z": float(row.get("mse_z", math.nan)),
            "return": float(row.get("return", math.nan)),
            "terminations": int(row.get("terminations", 0)),
            "finished": bool(finished),
            "worker": self.worker,
        }

    def poll(self) -> None:
        """Report the rows not sent yet, if the file changed."""
        stamp = self._stamp()
        if stamp == self.stamp:
            return
        self.stamp = stamp
        self._send([r for r in self._rows() if int(r["timesteps"]) not in self.sent], False)

    def finish(self) -> None:
        """Report what is left, the last row marked ``finished`` (sent again if need be)."""
        rows = self._rows()
        new = [r for r in rows if int(r["timesteps"]) not in self.sent] or rows[-1:]
        self._send(new, True)

    def fail(self, text: str) -> None:
        """Report the trial's failure (its traceback) as its final result."""
        from ray import tune

        tune.report({"timesteps": 0, "cost": math.inf, SCORE: math.inf, "finished": True,
                     "failed": True, "error": text, "worker": self.worker})  # fmt: skip

    def _send(self, rows: list[dict], finished: bool) -> None:
        from ray import tune

        for i, row in enumerate(rows):
            self.sent.add(int(row["timesteps"]))
            tune.report(self.metrics(row, finished and i == len(rows) - 1))


def _report_callback(reporter: _Reporter) -> Any:
    """An SB3 callback that polls ``reporter`` at every rollout start (after the run's own
    evaluation callback, which writes ``evaluations.json`` there)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class TuneReport(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            reporter.poll()

    return TuneReport()


def _trial(config: dict, settings: dict) -> None:
    """One trial: a rov-train run in ``OUT/trials/<trial_id>``, its evaluations reported.

    A folder left by an earlier attempt of the same trial (its worker was killed, or the
    sweep resumed) is continued from its latest checkpoint; without one it starts afresh.
    Any exception is reported as the trial's failure, with its traceback, and not raised:
    retrying it would fail the same way (worker deaths are what Tune retries).
    """
    from ray import tune

    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.training import TrainingError, find_checkpoint, read_checkpoint_config, run

    trial_id = tune.get_context().get_trial_id()
    out = Path(settings["out"]) / TRIALS_DIR / trial_id
    reporter = _Reporter(out / "evaluations.json")
    try:
        space = SearchSpace.from_json(settings["space"])
        hp = hpmod.validate(space.algo, space.hyperparameters(config, settings["timesteps"]))
        train = replace(settings["template"], out=out, hyperparams=hp)
        ckpt, done = None, 0
        if (out / "checkpoints" / "latest.json").is_file():
            try:
                ckpt = find_checkpoint(out)
                done = int(read_checkpoint_config(ckpt)["num_timesteps"])
            except (TrainingError, KeyError, ValueError):
                ckpt, done = None, 0
        if ckpt is None or done < train.timesteps:
            run(train, resume_from=ckpt, extra_callbacks=[_report_callback(reporter)], force=True)
        reporter.finish()
    except Exception:
        reporter.fail(traceback.format_exc())


def _dirname(trial: Any) -> str:
    return str(trial.trial_id)


# ----------------------------------------------------------------------- tables
def new_row(trial_id: str, number: int, sampled: Mapping[str, Any], space: SearchSpace) -> dict:
    """A trials-table row for a trial that has not reported yet (``number``: its place in
    the order the trials started, from 1)."""
    return {
        "trial": str(trial_id),
        "number": int(number),
        "state": "pending",
        "why": "",
        "score": None,
        "best_timesteps": None,
        "timesteps": 0,
        "curve": [],
        "hyperparameters": space.searched(sampled),
        "config": dict(sampled),
        "failures": 0,
        "worker": None,
        "error": None,
        "traceback": None,
        "out": f"{TRIALS_DIR}/{trial_id}",
    }


def add_result(row: dict, result: Mapping[str, Any]) -> None:
    """Fold one Tune result of the trial into its row."""
    if result.get("worker"):
        row["worker"] = result["worker"]
    if result.get("failed"):
        return
    if "timesteps" not in result or "cost" not in result:
        return
    t, c = int(result["timesteps"]), float(result["cost"])
    curve = {int(p[0]): p[1] for p in row["curve"]}
    curve[t] = c
    row["curve"] = [[k, curve[k]] for k in sorted(curve)]
    row["timesteps"] = max(row["curve"][-1][0], int(row.get("timesteps") or 0))
    best_t, best_c = min(row["curve"], key=lambda p: (p[1], p[0]))
    row["score"], row["best_timesteps"] = best_c, best_t
    if row["state"] in ("pending", "running"):
        row["state"] = "running"


def finish_row(row: dict, last: Mapping[str, Any] | None, scheduler: str) -> None:
    """Set the state of a trial that ended without a Tune error."""
    last = last or {}
    if last.get("failed"):
        text = str(last.get("error") or "")
        row["state"], row["traceback"] = "failed", text
        row["error"] = _last_line(text)
        row["why"] = f"failed: {row['error']}"
    elif last.get("finished"):
        row["state"], row["why"] = "completed", f"completed {row['timesteps']} steps"
    elif row["curve"]:
        row["state"] = "stopped"
        row["why"] = f"stopped by {scheduler} at {row['timesteps']} steps"
    else:
        row["state"], row["why"] = "stopped", "stopped before its first evaluation"


def mark_lost(rows: Any, known: set[str]) -> None:
    """Mark the unfinished rows of trials that Tune no longer knows: a sweep killed before
    Tune saved its state again loses the trials it had started since, and draws their
    configurations anew (the searcher's state is restored too) under new ids."""
    for row in rows:
        if row["trial"] not in known and row["state"] in ("pending", "running"):
            row["state"] = "lost"
            row["why"] = "interrupted with the sweep, before Tune saved it; drawn again"


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def best_row(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The trial with the lowest score (ties: the earlier trial); None if none scored."""
    scored = [r for r in rows if r.get("score") is not None and r["state"] not in UNRANKED]
    if not scored:
        return None
    return min(scored, key=lambda r: (r["score"], r["number"]))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(", ", ": "))
    return str(v)


def _steps(t: Any) -> str:
    if t is None:
        return ""
    t = int(t)
    return f"{t // 1000}k" if t >= 1000 and t % 1000 == 0 else str(t)


def render_markdown(info: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str:
    """The trials table as Markdown: ranked by score, each trial's curve and failures below."""
    names = list(info.get("parameters", []))
    ranked = sorted(rows, key=lambda r: (r.get("score") is None or r["state"] in UNRANKED,
                                         r.get("score") or 0.0, r["number"]))  # fmt: skip
    lines = [
        f"# rov-sweep: {info.get('algo', '').upper()} on {info.get('env_id', '')}",
        "",
        f"{len(rows)} of {info.get('trials')} trials, {info.get('timesteps')} steps each, "
        f"scheduler {info.get('scheduler')}, seed {info.get('seed')}; score: the best "
        "evaluation cost of the run (task cost on the held-out seeds, lower is better).",
        "",
    ]
    head = ["rank", "trial", "state", "score", "at", "steps", *names, "why"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---" for _ in head) + "|")
    for i, r in enumerate(ranked, 1):
        hp = r.get("hyperparameters", {})
        cells = [
            str(i) if r.get("score") is not None and r["state"] not in UNRANKED else "",
            r["trial"],
            r["state"],
            _fmt(r.get("score")),
            _steps(r.get("best_timesteps")),
            _steps(r.get("timesteps")),
            *(_fmt(hp.get(n)).replace("|", "\\|") for n in names),
            str(r.get("why", "")).replace("|", "\\|"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Curves (timesteps: cost)", ""]
    for r in sorted(rows, key=lambda r: r["number"]):
        pts = ", ".join(f"{_steps(t)}: {c:.4g}" for t, c in r["curve"]) or "none"
        lines.append(f"- {r['trial']}: {pts}")
    failed = [r for r in rows if r.get("traceback")]
    if failed:
        lines += ["", "## Failures", ""]
        for r in sorted(failed, key=lambda r: r["number"]):
            lines += [f"### {r['trial']}", "", "```", str(r["traceback"]).rstrip(), "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def render_csv(info: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str:
    """The trials table as CSV: one row per trial, curve as JSON."""
    names = list(info.get("parameters", []))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["trial", "state", "why", "score", "best_timesteps", "timesteps", "failures",
                "worker", *names, "curve", "traceback"])  # fmt: skip
    for r in sorted(rows, key=lambda r: r["number"]):
        hp = r.get("hyperparameters", {})
        score = "" if r.get("score") is None else repr(r["score"])
        w.writerow([r["trial"], r["state"], r.get("why", ""), score, r.get("best_timesteps") or "", r.get("timesteps") or 0,
                    r.get("failures", 0), r.get("worker") or "",
                    *(json.dumps(hp.get(n)) for n in names), json.dumps(r["curve"]),
                    r.get("traceback") or ""])  # fmt: skip
    return buf.getvalue()


def best_yaml(info: Mapping[str, Any], row: Mapping[str, Any], space: SearchSpace) -> str:
    """``best.yaml``: the trial's hyperparameters in the layout of train/<algo>.yaml."""
    import yaml

    hp = space.hyperparameters(row["config"], info.get("timesteps"))
    header = (
        f"# Written by rov-sweep: the best of {info.get('algo')} trials in {info.get('out')}\n"
        f"# trial {row['trial']}: best evaluation cost {row['score']:.6g} at "
        f"{row['best_timesteps']} of {row['timesteps']} steps ({row['state']}).\n"
        f"# rov-train --algo {info.get('algo')} --config best.yaml --out DIR\n"
    )
    body = yaml.safe_dump({space.env_id: hp}, sort_keys=False, default_flow_style=None)
    return header + body


def write_tables(out: Path, info: Mapping[str, Any], rows: Sequence[Mapping[str, Any]],
                 space: SearchSpace) -> None:  # fmt: skip
    """Write ``trials.md``, ``.csv``, ``.json`` and ``best.yaml`` (if a trial scored),
    each atomically."""
    out = Path(out)
    ordered = sorted(rows, key=lambda r: r["number"])
    best = best_row(ordered)
    atomic_write_json(out / f"{TABLE}.json",
                      {"sweep": dict(info), "best": best["trial"] if best else None,
                       "trials": ordered}, allow_nan=False, default=str)  # fmt: skip
    atomic_write_text(out / f"{TABLE}.csv", render_csv(info, ordered))
    atomic_write_text(out / f"{TABLE}.md", render_markdown(info, ordered))
    if best is not None:
        atomic_write_text(out / BEST_FILE, best_yaml(info, best, space))


def read_rows(out: Path) -> list[dict]:
    """The rows of an existing ``trials.json`` (empty if there is none)."""
    try:
        return list(json.loads((Path(out) / f"{TABLE}.json").read_text())["trials"])
    except (OSError, ValueError, KeyError, TypeError):
        return []


def _recorder(out: Path, info: dict, space_json: dict) -> Any:
    """A Tune callback that keeps the trials table and writes it as trials finish."""
    from ray import tune

    class Recorder(tune.Callback):
        def __init__(self) -> None:
            self.out, self.info, self.space_json = Path(out), info, space_json
            self.rows: dict[str, dict] = {}

        def setup(self, **info: Any) -> None:
            self.rows = {r["trial"]: r for r in read_rows(self.out)}

        def _row(self, trial: Any) -> dict:
            tid = str(trial.trial_id)
            if tid not in self.rows:
                number = 1 + max((r["number"] for r in self.rows.values()), default=0)
                space = SearchSpace.from_json(self.space_json)
                self.rows[tid] = new_row(tid, number, trial.config, space)
            return self.rows[tid]

        def _write(self) -> None:
            write_tables(self.out, self.info, list(self.rows.values()),
                         SearchSpace.from_json(self.space_json))  # fmt: skip

        def on_trial_start(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            row = self._row(trial)
            row["state"] = "running"
            mark_lost(self.rows.values(), {str(t.trial_id) for t in trials})
            self._write()

        def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict,
                            **info: Any) -> None:  # fmt: skip
            add_result(self._row(trial), result)
            self._write()

        def on_trial_recover(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            row = self._row(trial)
            row["failures"] = int(row.get("failures", 0)) + 1
            row["why"] = f"retried after: {_last_line(_error_text(trial))}"
            self._write()

        def on_trial_complete(self, iteration: int, trials: list, trial: Any,
                              **info: Any) -> None:  # fmt: skip
            row = self._row(trial)
            finish_row(row, trial.last_result, self.info.get("scheduler", "the scheduler"))
            self._write()
            _say(f"trial {row['trial']}: {row['why']}"
                 + (f", best cost {row['score']:.4g}" if row["state"] != "failed"
                    and row["score"] is not None else ""))  # fmt: skip

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            row = self._row(trial)
            text = _error_text(trial)
            row["state"], row["traceback"], row["error"] = "failed", text, _last_line(text)
            row["why"] = f"failed: {row['error']}"
            self._write()
            _say(f"trial {row['trial']}: {row['why']}")

        def on_experiment_end(self, trials: list, **info: Any) -> None:
            mark_lost(self.rows.values(), {str(t.trial_id) for t in trials})
            self._write()

    return Recorder()


def _error_text(trial: Any) -> str:
    path = getattr(trial, "error_file", None)
    if path:
        try:
            return Path(path).read_text()
        except OSError:
            pass
    try:
        err = trial.get_error()
    except Exception:  # the error file may be missing on another node's storage
        err = None
    return str(err) if err is not None else "the trial's worker failed (no error text)"


def _say(text: str) -> None:
    print(f"{PROG}: {text}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------- the command
def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if not 1 <= value <= 10**12:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2**32), got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rov-sweep``."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Hyperparameter search for rov-train on Ray Tune: Optuna's TPE sampler, "
        "ASHA (or the median stopping rule) on the periodic evaluations' task cost.",
    )
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), help="algorithm (required)")
    p.add_argument("--trials", type=_positive, help="number of trials (required)")
    p.add_argument("--timesteps", type=_positive, help="environment steps per trial (required)")
    p.add_argument(
        "--scenario", default=None, help="train on a scenario's env kwargs (rov_gym.scenarios)"
    )
    p.add_argument(
        "--env-kwargs", default=None, help="env keyword arguments as JSON, on top of --scenario"
    )
    p.add_argument("--search-space", type=Path, default=None,
                   help="search-space YAML file (default train/<algo>_search.yaml)")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="the sweep's folder (required)")
    p.add_argument("--resume", type=Path, default=None, metavar="DIR",
                   help="continue the interrupted sweep in DIR with its own settings")  # fmt: skip
    p.add_argument("--force", action="store_true", help="replace a previous sweep in --out")
    p.add_argument("--address", default=None,
                   help="the Ray cluster to join ('auto', 'ray://HOST:PORT'); default: a local "
                   "Ray with --workers CPUs")  # fmt: skip
    p.add_argument("--workers", type=_positive, default=1, help="trials at a time (default 1)")
    p.add_argument("--eval-freq", type=_positive, default=None,
                   help="steps between evaluations (default 10000)")  # fmt: skip
    p.add_argument("--eval-episodes", type=_positive, default=None,
                   help="held-out seeds per evaluation, from 900 (default 5)")  # fmt: skip
    p.add_argument("--checkpoint-freq", type=_positive, default=None,
                   help="steps between a trial's checkpoints, which a retried trial resumes "
                   "from (default 50000)")  # fmt: skip
    p.add_argument("--seed", type=_seed, default=None,
                   help="seed of the sampler and of every trial's training (default 0)")  # fmt: skip
    p.add_argument("--scheduler", choices=SCHEDULERS, default=None,
                   help="asha (default), median (median stopping rule) or none")  # fmt: skip
    p.add_argument("--grace-period", type=_positive, default=None,
                   help="steps before the scheduler may stop a trial "
                   "(default: a quarter of --timesteps, at least --eval-freq)")  # fmt: skip
    p.add_argument("--reduction-factor", type=_positive, default=None,
                   help="ASHA's reduction factor (default 3)")  # fmt: skip
    p.add_argument("--startup-trials", type=_positive, default=None,
                   help="random trials before TPE models the results (default: a third of "
                   "--trials, 1 to 10)")  # fmt: skip
    p.add_argument("--max-failures", type=int, default=None,
                   help="retries of a trial whose worker or node died (default 2)")  # fmt: skip
    return p


#: Settings a sweep records in sweep.json, and their defaults.
_DEFAULTS = {
    "scenario": None,
    "env_kwargs": None,
    "search_space": None,
    "eval_freq": 10_000,
    "eval_episodes": 5,
    "checkpoint_freq": 50_000,
    "seed": 0,
    "scheduler": "asha",
    "grace_period": None,
    "reduction_factor": 3,
    "startup_trials": None,
    "max_failures": 2,
}
_REQUIRED = ("algo", "trials", "timesteps")


@dataclass
class Sweep:
    """A validated sweep: its settings, search space and the template of its trials."""

    out: Path
    settings: dict
    space: SearchSpace
    template: Any
    resume: bool
    workers: int
    address: str | None

    def info(self) -> dict:
        """What the tables say about the sweep."""
        s = self.settings
        return {"algo": s["algo"], "env_id": self.space.env_id, "trials": s["trials"],
                "timesteps": s["timesteps"], "scheduler": s["scheduler"], "seed": s["seed"],
                "scenario": s["scenario"], "search_space": self.space.source,
                "score": SCORE, "parameters": [p.name for p in self.space.params],
                "out": str(self.out)}  # fmt: skip


def _arg_value(args: argparse.Namespace, key: str) -> Any:
    value = getattr(args, key)
    return str(value) if isinstance(value, Path) else value


def prepare(args: argparse.Namespace) -> Sweep:
    """Check the command line, the output folder, the search space and the trials' rov-train
    settings before any work; write ``sweep.json`` and mark the folder.

    Raises
    ------
    SweepError, UsageError, OutputError, HyperparameterError, TrainingError
    """
    given = {k: _arg_value(args, k) for k in (*_REQUIRED, *_DEFAULTS)}
    if args.max_failures is not None and args.max_failures < 0:
        raise SweepError(f"--max-failures must be >= 0, got {args.max_failures}")
    if args.resume is not None:
        if args.force:
            raise SweepError("--resume continues a sweep and --force replaces one; choose one")
        if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
            raise SweepError("--resume DIR continues the sweep in DIR; leave out --out")
        out = Path(args.resume)
        require_tune()
        check_output_dir(out, resume=True, resumable=True, flag="--resume")
        if read_marker(out).get("command") != PROG or not (out / SETTINGS_FILE).is_file():
            raise SweepError(f"--resume {out}: not a folder written by {PROG} (no {SETTINGS_FILE})")
        try:
            saved = json.loads((out / SETTINGS_FILE).read_text())
            settings = saved["settings"]
        except (OSError, ValueError, KeyError) as e:
            raise SweepError(f"--resume {out}: cannot read {SETTINGS_FILE} ({e})") from None
        if given["search_space"] is not None:
            given["search_space"] = str(Path(given["search_space"]).resolve())
        for key, value in given.items():
            if value is not None and value != settings.get(key):
                raise SweepError(
                    f"--resume continues the sweep with its own settings ({key}="
                    f"{settings.get(key)!r}); leave out --{key.replace('_', '-')}"
                )
        from ray import tune

        if not tune.Tuner.can_restore(str((out / TUNE_DIR).resolve())):
            raise SweepError(f"--resume {out}: no Ray Tune state in {out / TUNE_DIR} to restore")
    else:
        for key in ("algo", "trials", "timesteps", "out"):
            if getattr(args, key) is None:
                raise SweepError(f"--{key} is required (or --resume DIR to continue a sweep)")
        out = Path(args.out)
        settings = {k: (given[k] if given[k] is not None else _DEFAULTS.get(k)) for k in given}
        require_tune()
        check_output_dir(out, force=args.force, resumable=True)
    s = settings
    if s["grace_period"] is None:
        quarter = -(-s["timesteps"] // 4)
        s["grace_period"] = max(s["eval_freq"], -(-quarter // s["eval_freq"]) * s["eval_freq"])
    if s["startup_trials"] is None:
        s["startup_trials"] = max(1, min(10, s["trials"] // 3))
    if args.resume is not None:  # the space the trials were drawn from, even if the file changed
        space = SearchSpace.from_json(saved["space"])
    else:
        if s["search_space"] is not None:
            s["search_space"] = str(Path(s["search_space"]).resolve())
        space = load_search_space(s["algo"], DEFAULT_ENV, s["search_space"])
    template = _template(s, out)
    sweep = Sweep(out, s, space, template, args.resume is not None, args.workers, args.address)
    if not sweep.resume:
        import shutil

        if args.force and is_run(out):
            shutil.rmtree(out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / TRIALS_DIR).mkdir(exist_ok=True)
        except OSError as e:
            raise SweepError(f"--out {out} is not writable ({e.strerror or e})") from None
        write_marker(out, PROG, {"algo": s["algo"], "trials": s["trials"]})
        atomic_write_json(out / SETTINGS_FILE, {"settings": s, "space": space.to_json()})
    return sweep


def _template(s: Mapping[str, Any], out: Path) -> Any:
    """The rov-train settings every trial shares, checked as rov-train checks them."""
    from rov_gym.train import cli as train_cli

    argv = ["--algo", s["algo"], "--out", str((out / TRIALS_DIR / "_").resolve()),
            "--seed", str(s["seed"]), "--timesteps", str(s["timesteps"]),
            "--eval-freq", str(s["eval_freq"]), "--eval-episodes", str(s["eval_episodes"]),
            "--checkpoint-freq", str(s["checkpoint_freq"]), "--no-progress",
            "--no-tensorboard", "--threads", "1"]  # fmt: skip
    if s["scenario"] is not None:
        argv += ["--scenario", s["scenario"]]
    if s["env_kwargs"] is not None:
        argv += ["--env-kwargs", s["env_kwargs"]]
    config, _ = train_cli.config_from_args(train_cli.build_parser().parse_args(argv))
    return config


def make_search(space: SearchSpace, seed: int, startup_trials: int) -> Any:
    """Ray Tune's ``OptunaSearch`` with a seeded TPE sampler (multivariate, the first
    ``startup_trials`` drawn at random) and the space's start points enqueued first: with
    one trial at a time, the same seed gives the same suggestions for the same results."""
    import warnings

    import optuna
    from ray.tune.search.optuna import OptunaSearch

    with warnings.catch_warnings():  # multivariate TPE is "experimental" in Optuna
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=seed, multivariate=True, n_startup_trials=startup_trials
        )
    return OptunaSearch(
        space=space.tune_space(),
        metric=SCORE,
        mode="min",
        sampler=sampler,
        points_to_evaluate=space.points() or None,
    )


def run_sweep(sweep: Sweep) -> int:
    """Run (or continue) the sweep; the exit status (0 when a trial was scored, else 1)."""
    import logging
    import warnings

    import optuna
    from ray import tune
    from ray.tune.logger import CSVLoggerCallback, JsonLoggerCallback
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler, MedianStoppingRule

    from rov_gym.ray_backend import ray_session

    s = sweep.settings
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    # a retried trial reports its evaluations again; Optuna keeps the first of each step
    warnings.filterwarnings("ignore", message="The reported value is ignored because")
    logging.getLogger("ray.tune").setLevel(logging.ERROR)
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    # Tune's own result logs as JSON and CSV (OUT/tune/<trial>/), not TensorBoard files
    os.environ["TUNE_DISABLE_AUTO_CALLBACK_LOGGERS"] = "1"
    # Tune's experiment state (what --resume restores) saved at least every 10 s
    os.environ.setdefault("TUNE_GLOBAL_CHECKPOINT_S", "10")
    out = sweep.out.resolve()
    trial_settings = {"out": str(out), "timesteps": s["timesteps"],
                      "space": sweep.space.to_json(), "template": sweep.template}  # fmt: skip
    info = sweep.info()
    with ray_session(sweep.workers, sweep.address):
        trainable = tune.with_resources(
            tune.with_parameters(_trial, settings=trial_settings), {"cpu": 1}
        )
        recorder = _recorder(out, info, sweep.space.to_json())
        if sweep.resume:
            tuner = tune.Tuner.restore(str(out / TUNE_DIR), trainable, resume_unfinished=True,
                                       resume_errored=False, restart_errored=False)  # fmt: skip
            _say(f"resuming the sweep in {sweep.out}")
        else:
            if s["scheduler"] == "asha":
                scheduler = ASHAScheduler(time_attr="timesteps", max_t=s["timesteps"],
                                          grace_period=s["grace_period"],
                                          reduction_factor=s["reduction_factor"])  # fmt: skip
            elif s["scheduler"] == "median":
                scheduler = MedianStoppingRule(time_attr="timesteps",
                                               grace_period=s["grace_period"],
                                               min_samples_required=3)  # fmt: skip
            else:
                scheduler = FIFOScheduler()
            search = make_search(sweep.space, s["seed"], s["startup_trials"])
            tuner = tune.Tuner(
                trainable,
                tune_config=tune.TuneConfig(
                    metric=SCORE,
                    mode="min",
                    search_alg=search,
                    scheduler=scheduler,
                    num_samples=s["trials"],
                    max_concurrent_trials=sweep.workers,
                    trial_dirname_creator=_dirname,
                ),  # fmt: skip
                run_config=tune.RunConfig(
                    name=TUNE_DIR,
                    storage_path=str(out),
                    verbose=0,
                    callbacks=[recorder, JsonLoggerCallback(), CSVLoggerCallback()],
                    failure_config=tune.FailureConfig(max_failures=s["max_failures"]),
                ),  # fmt: skip
            )
            _say(f"{s['trials']} trials of {s['algo']}, {s['timesteps']} steps each, "
                 f"{sweep.workers} at a time, in {sweep.out}")  # fmt: skip
        tuner.fit()
    rows = read_rows(out)
    best = best_row(rows)
    unfinished = [r for r in rows if r["state"] in ("pending", "running")]
    if len([r for r in rows if r["state"] != "lost"]) < s["trials"] or unfinished:
        _say(f"the sweep stopped early; continue it with: {PROG} --resume {sweep.out}")
    if best is None:
        _say(f"no trial was scored; see {sweep.out / (TABLE + '.md')}")
        return 1
    _say(f"best: trial {best['trial']}, cost {best['score']:.4g} at {best['best_timesteps']} "
         f"steps; wrote {sweep.out / BEST_FILE} and {sweep.out / (TABLE + '.md')}")  # fmt: skip
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rov-sweep``; returns the exit status (2 for bad input)."""
    from rov_gym.train.hyperparams import HyperparameterError
    from rov_gym.train.training import TrainingError

    args = build_parser().parse_args(argv)
    try:
        sweep = prepare(args)
    except (SweepError, UsageError, OutputError, HyperparameterError, TrainingError) as e:
        return exit_usage(PROG, str(e))
    return run_sweep(sweep)


if __name__ == "__main__":
    sys.exit(main())
