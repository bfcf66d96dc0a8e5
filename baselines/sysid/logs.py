"""The episode-log format ``rov-sysid`` reads: checking, reading and finding logs.

Logs are written by :func:`rov_gym.rollout.write_episode_log` (with :func:`log_meta` as
its ``extra``, or without it, as ``rov-leaderboard --traces`` does) or, for a log built by
hand (:func:`rov_gym.baselines.sysid.plant.synthetic_log`), by :func:`write_trace`.

Log format (one file per episode)
---------------------------------
``.npz`` (``numpy.savez``, plain arrays, read with ``allow_pickle=False``) or ``.json``
(the same keys, arrays as nested lists, ``meta`` as an object). For an episode of ``n``
steps:

========================  ==============  ==========================================
key                       shape           meaning
========================  ==============  ==========================================
``time``                  ``(n,)``        episode time after each step (s)
``depth``, ``depth_ref``  ``(n,)``        true CG depth and reference after each step (m)
``pitch``                 ``(n,)``        true pitch after each step (rad)
``thrust``                ``(n, 4)``      produced thrust T1..T4 after each step (N)
``actions``               ``(n, n_act)``  the actions as the agent gave them (the env clips)
``rewards``               ``(n,)``        the env's rewards
``observations``          ``(n + 1, k)``  observations, the reset's first
``states``                ``(n + 1, 12)`` true ``[x y z phi theta psi u v w p q r]``, the reset's first
``meta``                  JSON string     see below
========================  ==============  ==========================================

``meta``: ``format`` (``"rov-gym-episode-log"``), ``format_version`` (1), ``seed``,
``n_steps`` (the episode's full length), ``steps`` (``n``), ``terminated``,
``termination_reason``, ``start`` (``time``, ``depth``, ``depth_ref``, ``thrust`` after the
reset), ``env_kwargs`` (what the env was built with; a scenario's ``env_kwargs``) and,
from :func:`log_meta`, ``control_period``, ``substeps``, ``actuation_delay``,
``action_mode``, ``thrust_limit``, ``thruster_time_constant`` (else they are derived from
``env_kwargs``), plus any extra keys (``agent``, ``scenario``, ``excitation``). This is the
layout of :func:`rov_gym.rollout.write_episode_log` with a ``record="full"`` episode
record.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.atomic import atomic_write_bytes, atomic_write_text
from rov_gym.baselines.identified import SysIdError
from rov_gym.datafile import read_json
from rov_gym.vehicle import VehicleParams

#: The log format this module reads (``meta.format`` and ``meta.format_version``).
LOG_FORMAT = "rov-gym-episode-log"
LOG_FORMAT_VERSION = 1
#: Arrays of a log and their row count relative to the ``n`` steps (0: n, 1: n + 1).
LOG_ARRAYS = {
    "time": 0,
    "depth": 0,
    "depth_ref": 0,
    "pitch": 0,
    "thrust": 0,
    "actions": 0,
    "rewards": 0,
    "observations": 1,
    "states": 1,
}
REQUIRED_ARRAYS = ("time", "thrust", "actions", "states")


def log_meta(env: Any) -> dict[str, Any]:
    """The env's configuration as a log's ``meta`` keys (module docstring), for the
    ``extra`` of :func:`rov_gym.rollout.write_episode_log`."""
    config = getattr(env, "unwrapped", env).config
    return {
        "control_period": float(config.control_period),
        "substeps": int(config.substeps),
        "actuation_delay": float(config.actuation_delay),
        "action_mode": str(config.action_mode),
        "thrust_limit": float(config.vehicle.thrust_limit),
        "thruster_time_constant": float(config.vehicle.thruster_time_constant),
    }


def write_trace(path: str | os.PathLike, trace: Mapping[str, Any]) -> Path:
    """Write a log (arrays and ``meta``) as ``.npz`` or ``.json`` by the suffix, atomically."""
    path = Path(path)
    meta = dict(trace["meta"])
    arrays = {k: np.asarray(trace[k], float) for k in LOG_ARRAYS if k in trace}
    if path.suffix == ".json":
        doc = {"meta": meta, **{k: v.tolist() for k, v in arrays.items()}}
        return atomic_write_text(path, json.dumps(doc) + "\n")
    if path.suffix != ".npz":
        raise SysIdError(f"{path}: a log must be written as .npz or .json")
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    return atomic_write_bytes(path, buf.getvalue())


@dataclass
class Trace:
    """One logged episode as the identification reads it (validated)."""

    path: Path
    meta: dict
    states: np.ndarray
    """``(n + 1, 12)`` true states, the reset's first."""
    thrust: np.ndarray
    """``(n + 1, 4)`` produced thrust (N), the reset's first."""
    actions: np.ndarray
    """``(n, n_act)`` actions, clipped to [-1, 1] as the env applied them."""
    time: np.ndarray
    """``(n + 1,)`` time (s)."""
    control_period: float
    substeps: int
    delay_steps: int
    active: tuple
    thrust_limit: float
    time_constant: float
    vehicle: VehicleParams
    """The nominal vehicle the env was built with (its known rigid-body values)."""

    @property
    def steps(self) -> int:
        return self.actions.shape[0]

    def commands(self) -> np.ndarray:
        """``(n, 4)`` commands T1..T4 (N) reaching the thrusters at each step (delay applied)."""
        cmd = np.zeros((self.steps, 4))
        cmd[:, list(self.active)] = self.actions * self.thrust_limit
        if self.delay_steps:
            cmd = np.vstack([np.zeros((self.delay_steps, 4)), cmd])[: self.steps]
        return cmd


def _load(path: Path) -> dict[str, Any]:
    if path.suffix == ".json":
        doc = read_json(path, SysIdError)
        if not isinstance(doc, dict):
            raise SysIdError(f"{path}: a JSON log must be an object with 'meta' and arrays")
        return doc
    try:
        with np.load(path, allow_pickle=False) as data:
            doc = {k: data[k] for k in data.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        raise SysIdError(
            f"{path}: cannot be read as an .npz episode log (truncated or not a log): "
            f"{type(exc).__name__}: {exc}"
        ) from None
    if "meta" in doc:
        try:
            doc["meta"] = json.loads(str(doc["meta"]))
        except json.JSONDecodeError as exc:
            raise SysIdError(f"{path}: its 'meta' is not valid JSON ({exc.msg})") from None
    return doc


def read_trace(path: str | os.PathLike) -> Trace:
    """Read and check one episode log (module docstring); raise :class:`SysIdError` naming
    the file and the step for a truncated, non-finite or foreign log."""
    from rov_gym.config import ACTION_MODES

    path = Path(path)
    doc = _load(path)
    meta = _checked_meta(path, doc)
    arrays = _checked_arrays(path, doc, meta)
    thrust0, time0 = _checked_start(path, meta)
    cfg = _task_config(path, meta)
    dt = float(meta.get("control_period", cfg.control_period))
    mode = str(meta.get("action_mode", cfg.action_mode))
    if mode not in ACTION_MODES:
        raise SysIdError(f"{path}: unknown action_mode {mode!r}")
    active = ACTION_MODES[mode]
    if arrays["actions"].shape[1:] != (len(active),):
        raise SysIdError(
            f"{path}: 'actions' must have {len(active)} columns for action_mode {mode!r}"
        )
    delay = float(meta.get("actuation_delay", cfg.actuation_delay))
    return Trace(
        path=path,
        meta=meta,
        states=arrays["states"],
        thrust=np.vstack([thrust0, arrays["thrust"]]),
        actions=np.clip(arrays["actions"], -1.0, 1.0),
        time=np.concatenate([[time0], arrays["time"]]),
        control_period=dt,
        substeps=int(meta.get("substeps", cfg.substeps)),
        delay_steps=int(round(delay / dt)),
        active=tuple(active),
        thrust_limit=float(meta.get("thrust_limit", cfg.vehicle.thrust_limit)),
        time_constant=float(
            meta.get("thruster_time_constant", cfg.vehicle.thruster_time_constant)
        ),  # fmt: skip
        vehicle=cfg.vehicle,
    )


def _checked_meta(path: Path, doc: dict[str, Any]) -> dict[str, Any]:
    """The log's ``meta``, of this format and version, with every required array present."""
    meta = doc.get("meta")
    if not isinstance(meta, dict) or meta.get("format") != LOG_FORMAT:
        raise SysIdError(f"{path}: not an rov-gym episode log (meta.format must be {LOG_FORMAT!r})")
    if meta.get("format_version") != LOG_FORMAT_VERSION:
        raise SysIdError(
            f"{path}: log format version {meta.get('format_version')!r}; this rov-sysid "
            f"reads version {LOG_FORMAT_VERSION}"
        )
    for key in REQUIRED_ARRAYS:
        if key not in doc:
            hint = " (write the full record: true states and observations)" if key in (
                "states", "observations") else ""  # fmt: skip
            raise SysIdError(f"{path}: missing array {key!r}{hint}")
    return meta


def _checked_arrays(path: Path, doc: dict[str, Any], meta: dict[str, Any]) -> dict[str, np.ndarray]:
    """The log's arrays as floats: numeric, one row a step as ``meta.steps`` says (a
    shorter one is a truncated log), the columns of the state and the thrust, finite."""
    arrays: dict[str, np.ndarray] = {}
    for key in LOG_ARRAYS:
        if key not in doc:
            continue
        try:
            arr = np.asarray(doc[key], dtype=float)
        except (TypeError, ValueError):
            raise SysIdError(f"{path}: array {key!r} is not numeric") from None
        arrays[key] = arr
    n = arrays["actions"].shape[0]
    expected = meta.get("steps", n)
    if not isinstance(expected, int) or expected < 1:
        raise SysIdError(f"{path}: meta.steps must be a positive integer, got {expected!r}")
    for key, arr in arrays.items():
        rows = expected + LOG_ARRAYS[key]
        if arr.ndim == 0 or arr.shape[0] != rows:
            got = 0 if arr.ndim == 0 else arr.shape[0]
            raise SysIdError(
                f"{path}: truncated at step {max(0, got - LOG_ARRAYS[key])}: {key!r} has {got} "
                f"rows, the log says {expected} steps ({rows} rows)"
            )
    if arrays["states"].shape[1:] != (12,) or arrays["thrust"].shape[1:] != (4,):
        raise SysIdError(f"{path}: 'states' must have 12 columns and 'thrust' 4")
    for key, arr in arrays.items():
        bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
        if bad.any():
            row = int(np.argmax(bad))
            step = row if LOG_ARRAYS[key] else row + 1
            raise SysIdError(
                f"{path}: non-finite value in {key!r} at step {step} (row {row}); the log "
                "cannot be used"
            )
    return arrays


def _checked_start(path: Path, meta: dict[str, Any]) -> tuple[np.ndarray, float]:
    """The thrust (N) and the time (s) the log starts from (``meta.start``)."""
    start = meta.get("start", {})
    thrust0 = np.asarray(start.get("thrust", np.zeros(4)), float)
    time0 = float(start.get("time", 0.0))
    if thrust0.shape != (4,) or not np.all(np.isfinite(thrust0)) or not math.isfinite(time0):
        raise SysIdError(f"{path}: meta.start.thrust must be 4 finite numbers")
    return thrust0, time0


def _task_config(path: Path, meta: dict[str, Any]) -> Any:
    """The ``TaskConfig`` of the env the log was made in (``meta.env_kwargs``, without its
    plant factors), refused for moving water."""
    from rov_gym.config import TaskConfig

    env_kwargs = meta.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise SysIdError(f"{path}: meta.env_kwargs must be a mapping")
    current = env_kwargs.get("current")
    if current:
        raise SysIdError(
            f"{path}: the log was made in moving water (env_kwargs.current); the regressor uses "
            "the body velocity, not the velocity relative to the water: log in still water"
        )
    try:
        return TaskConfig.from_kwargs(**{k: v for k, v in env_kwargs.items()
                                         if k not in ("mismatch", "randomize")})  # fmt: skip
    except (TypeError, ValueError) as exc:
        raise SysIdError(f"{path}: meta.env_kwargs do not build an env: {exc}") from None


def find_traces(folder: str | os.PathLike, scenario: str | None = None) -> list[Path]:
    """The ``.npz`` and ``.json`` logs under ``folder`` (recursively, sorted by path), of
    ``scenario`` when their ``meta`` names one."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SysIdError(f"--traces {folder}: no such folder")
    paths = sorted(p for p in folder.rglob("*") if p.suffix in (".npz", ".json") and p.is_file())
    if scenario is None:
        return paths
    out = []
    for p in paths:
        try:
            meta = _load(p).get("meta", {})
        except SysIdError:
            out.append(p)  # read_trace will name its problem
            continue
        if not isinstance(meta, dict) or meta.get("scenario", scenario) == scenario:
            out.append(p)
    return out
