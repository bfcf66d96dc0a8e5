"""``rov-sysid``: identify PoseiBoT's heave and pitch parameters from logged episodes.

Pipeline: log episodes (or read the leaderboard's), build Fossen's regressor form of the
heave and pitch equations from the logged true states and thrusts, fit the open parameters
by linear least squares with their standard errors, report the residuals and a validation
on held-out episodes, and write ``identified.json``, which an MPC reads as its model
(``make_agent("mpc-sysid:DIR", env)``, or ``model=FILE`` for ``mpc-kf`` and
``mpc-offset-free``; :mod:`rov_gym.baselines.offset_free`).

The regressor (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2011,
sec. 6.5 and ch. 7; the linear-in-parameters form of eq. 3)
-------------------------------------------------------------------------------------------
Heave (the kernel's ``w`` equation, still water):

.. math::

    (m - Z_{\\dot w})\\,\\dot w = Z_T + q (m - X_{\\dot u}) u - p (m - Y_{\\dot v}) v
        - (Z_w + Z_{w|w|} |w|)\\, w + (W - B) \\cos\\theta\\cos\\phi

Pitch (row 2 of the rotational equations, ``J = I_G + M_A,rot``, ``h = J nu_2``):

.. math::

    J_{21}\\dot p + (I_y - M_{\\dot q})\\dot q + J_{23}\\dot r = M_T - r h_1 + p h_3
        - (X_{\\dot u} - Z_{\\dot w})\\, w u - (M_q + M_{q|q|}|q|)\\, q
        + z_B B \\sin\\theta + x_B B \\cos\\theta\\cos\\phi

Thrusters: ``T = g T_lag`` with ``T_lag`` the first-order lag of the commands (exact,
from the logged actions and the known time constant and delay).

Each equation is integrated over one control period (no numerical derivative: the
velocity increments are exact), the thrust integral by the Simpson rule that the env's
RK4 applies to it (exact for the env), the state terms by the trapezoid rule, and solved
for the velocity increment, so that the equation error is the force the model misses over
the step (independent of the regressors, as least squares' standard errors assume; with
``m Δw`` as a regressor instead, that error would sit in a regressor and bias the fit). The
known terms (the rigid-body mass and inertia, the thruster geometry, the small Coriolis and
Munk terms with the added mass scaled by the heave fit's factor) go into the force column:

* heave, ``Δw = a_0 (∫Z_T + ∫C_h) - a_1 ∫w - a_2 ∫|w|w - a_3 ∫cos(theta)cos(phi)`` with
  ``C_h = q (m - X_udot) u - p (m - Y_vdot) v`` and
  ``a = [1, Z_w, Z_w|w|, B - W] / (m - Z_wdot)``;
* pitch, ``Δq = b_0 ∫M' - b_1 ∫q - b_2 ∫|q|q - b_3 ∫sin(theta) + b_4 ∫cos(theta)cos(phi)``
  with ``M' = M_T - J_21 ṗ - J_23 ṙ - r h_1 + p h_3 - (X_udot - Z_wdot) w u`` and
  ``b = [1, M_q, M_q|q|, -z_B B, x_B B] / (I_y - M_qdot)`` (``-z_B B = BG B`` is the
  metacentric, pitch restoring, stiffness);
* thrust, ``T_p,k+1 - e T_p,k = g (1 - e) T_cmd,k`` per vertical thruster
  (``e = exp(-dt / t_T)``), for the thrust gain ``g``.

Linear least squares per equation gives ``a``, ``b``, ``g`` and their covariance; Fossen's
parameters follow, ``Z_wdot = m - 1 / a_0``, ``Z_w = a_1 / a_0``, ..., with their standard
errors by the delta method (:func:`fossen_parameters`).

The regressor uses the **true state** of the logs (the env's ``info["state"]``) and the
**produced thrust** (``info["thrust"]``) with the commands (the actions): the fit is an
identification from perfect instruments, which isolates what the excitation makes
identifiable from what sensor noise would add (errors in the regressors bias least squares).

What each parameter needs (identifiability)
-------------------------------------------
* ``Z_wdot``: heave accelerations not proportional to the heave speed: a heave force that
  changes (PRBS steps, a chirp).
* ``Z_w`` and ``Z_w|w|`` separately: a *range* of heave speeds; at one speed only their sum
  ``Z_w + Z_w|w| |w|`` is seen (the two columns are collinear).
* ``B - W``: always seen (it is the constant column), once the other heave terms are.
* ``M_qdot``: pitch accelerations; it is 2.5 % of the pitch inertia, so it is seen only with
  strong pitch excitation (differential T3/T4 forcing).
* ``M_q``, ``M_q|q|``: pitch rates of several sizes; ``-z_B B``: pitch angles (the low
  frequency part of the pitch forcing, below the pitch resonance of about 1.4 rad/s).
* ``g``: commands that are not all zero.

``--excitation prbs`` or ``chirp`` adds random steps or a sweep in heave force and pitch
moment to a stabilising PD. A tracking episode (the leaderboard's traces) has no designed
excitation, but with the true state and no noise in the regressors the controller's own
reaction to sensor noise is enough here (docs/baselines.md); from measured states it would
not be. A regressor whose columns, each weighed by its coefficient's nominal size, are
rank-deficient (:func:`least_squares`) is refused with the parameters involved and nothing
is written; a parameter whose standard error exceeds 10 % of its nominal magnitude is
reported as not identifiable (its factor is ``null``, the MPC keeps the nominal value).

What the regressor cannot see
-----------------------------
The env's ``mismatch`` factors scale whole groups (every added-mass term, every damping
term, ...). The heave and pitch equations see ``Z_wdot`` and ``M_qdot`` of the added mass,
the heave and pitch damping, the buoyancy, the vertical position of the centre of
buoyancy (``center_of_buoyancy`` scales ``r_B``, whose only non-zero component is ``z_B``) and
the thrust gain. They do not see the surge, sway, roll and yaw added mass and damping: the
reported ``added_mass`` and ``damping`` factors are those of heave (and pitch), and apply to
the other degrees of freedom only under the mismatch model's assumption of one factor per
group. Without the produced thrust (a real vehicle has no thrust sensor), the heave
equation alone would not separate the thrust gain from the heave mass ``m - Z_wdot`` (nor
the damping and buoyancy scales from them): only their ratios to ``m - Z_wdot`` are
identifiable then (multiply the whole equation by any factor); the pitch equation could
tell them apart only through its known rigid inertia, ``M_qdot`` being 2.5 % of it.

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
written by :class:`TraceRecorder`, ``control_period``, ``substeps``, ``actuation_delay``,
``action_mode``, ``thrust_limit``, ``thruster_time_constant`` (else they are derived from
``env_kwargs``), plus any extra keys (``agent``, ``scenario``, ``excitation``). This is the
layout of ``rov_gym.rollout.write_episode_log`` with a full record; :func:`write_trace`
writes it.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.atomic import atomic_write_bytes, atomic_write_json, atomic_write_text
from rov_gym.state import TERMINATION_REASONS
from rov_gym.vehicle import VehicleParams

#: The log format this module reads and writes.
LOG_FORMAT = "rov-gym-episode-log"
LOG_FORMAT_VERSION = 1
#: The result format.
IDENTIFIED_FORMAT = "rov-sysid-identified"
IDENTIFIED_VERSION = 1
EXCITATIONS = ("leaderboard-traces", "prbs", "chirp")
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
#: A parameter whose standard error exceeds this share of its nominal magnitude is
#: reported as not identifiable.
IDENTIFIABLE_SE = 0.10
#: Excitation threshold: smallest / largest singular value of the regressor with each column
#: weighed by its coefficient's nominal size (:func:`least_squares`).
RANK_TOL = 1e-6
#: Heave speed (m/s) at which the damping factor's combination is reported: the cruise speed.
CRUISE_SPEED = 0.1


class SysIdError(ValueError):
    """An identification that cannot be done: bad logs, too little excitation, bad options."""


# =============================================================================== logs
class TraceRecorder:
    """Record an episode step by step in the log format (module docstring).

    ::

        rec = TraceRecorder(env, env_kwargs, {"agent": "pd"})
        obs, info = env.reset(seed=seed); rec.start(obs, info, seed)
        ...; obs, r, term, trunc, info = env.step(action); rec.step(action, obs, r, term, info)
        write_trace(path, rec.trace())

    Parameters
    ----------
    env:
        The env (its configuration is stored in ``meta``).
    env_kwargs:
        The keyword arguments the env was built with (plain JSON values).
    extra:
        More ``meta`` keys (``agent``, ``scenario``, ...).
    """

    def __init__(self, env: Any, env_kwargs: Mapping[str, Any] | None = None,
                 extra: Mapping[str, Any] | None = None) -> None:  # fmt: skip
        config = getattr(env, "unwrapped", env).config
        self.meta_base = {
            "format": LOG_FORMAT,
            "format_version": LOG_FORMAT_VERSION,
            "n_steps": int(config.n_steps),
            "env_kwargs": json.loads(json.dumps(dict(env_kwargs or {}))),
            "control_period": float(config.control_period),
            "substeps": int(config.substeps),
            "actuation_delay": float(config.actuation_delay),
            "action_mode": str(config.action_mode),
            "thrust_limit": float(config.vehicle.thrust_limit),
            "thruster_time_constant": float(config.vehicle.thruster_time_constant),
            **dict(extra or {}),
        }
        self._rows: dict[str, list] = {}
        self._start: dict[str, Any] = {}

    def start(self, obs: np.ndarray, info: Mapping[str, Any], seed: int | None) -> None:
        """The reset's observation and info."""
        self.seed = seed
        self._rows = {k: [] for k in LOG_ARRAYS}
        self._rows["observations"].append(np.asarray(obs, float).copy())
        self._rows["states"].append(np.asarray(info["state"], float).copy())
        self._start = {
            "time": float(info["time"]),
            "depth": float(info["depth"]),
            "depth_ref": float(info["depth_ref"]),
            "thrust": np.asarray(info["thrust"], float).tolist(),
        }
        self.terminated, self.reason = False, ""

    def step(self, action: Any, obs: np.ndarray, reward: float, terminated: bool,
             info: Mapping[str, Any]) -> None:  # fmt: skip
        """One ``env.step``: the action given and what it returned."""
        r = self._rows
        r["time"].append(float(info["time"]))
        r["depth"].append(float(info["depth"]))
        r["depth_ref"].append(float(info["depth_ref"]))
        r["pitch"].append(float(info["pitch"]))
        r["thrust"].append(np.asarray(info["thrust"], float).copy())
        r["actions"].append(np.asarray(action, float).reshape(-1).copy())
        r["rewards"].append(float(reward))
        r["observations"].append(np.asarray(obs, float).copy())
        r["states"].append(np.asarray(info["state"], float).copy())
        self.terminated = bool(terminated)
        self.reason = TERMINATION_REASONS[int(info.get("termination_reason", 0))]

    def trace(self) -> dict[str, Any]:
        """The episode so far as a log: arrays and ``meta`` (a dict)."""
        out: dict[str, Any] = {k: np.asarray(v, float) for k, v in self._rows.items()}
        n = out["time"].shape[0]
        if n == 0:
            raise SysIdError("the episode has no steps to log")
        meta = dict(self.meta_base)
        meta.update(seed=self.seed, steps=n, terminated=self.terminated,
                    termination_reason=self.reason, start=self._start)  # fmt: skip
        out["meta"] = meta
        return out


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
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise SysIdError(
                f"{path} line {exc.lineno} column {exc.colno}: malformed or truncated JSON "
                f"({exc.msg})"
            ) from None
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
    from rov_gym.config import ACTION_MODES, TaskConfig

    path = Path(path)
    doc = _load(path)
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
    start = meta.get("start", {})
    thrust0 = np.asarray(start.get("thrust", np.zeros(4)), float)
    time0 = float(start.get("time", 0.0))
    if thrust0.shape != (4,) or not np.all(np.isfinite(thrust0)) or not math.isfinite(time0):
        raise SysIdError(f"{path}: meta.start.thrust must be 4 finite numbers")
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
        cfg = TaskConfig.from_kwargs(**{k: v for k, v in env_kwargs.items()
                                        if k not in ("mismatch", "randomize")})  # fmt: skip
    except (TypeError, ValueError) as exc:
        raise SysIdError(f"{path}: meta.env_kwargs do not build an env: {exc}") from None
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


# ========================================================================= excitation
class ExcitedPD:
    """A stabilising PD (depth and pitch) plus a heave-force and pitch-moment excitation.

    ``prbs``: random steps (a random telegraph signal, the practical PRBS of system
    identification; Ljung, *System Identification*, 1999, sec. 13.3) of random level in
    ``[0.3, 1]`` times the amplitude, each held 0.5-3 s. ``chirp``: logarithmic sine sweeps,
    heave from 0.02 to 0.5 Hz and pitch from 0.5 down to 0.03 Hz over the episode.

    Parameters
    ----------
    env:
        The env.
    excitation:
        ``"prbs"`` or ``"chirp"``.
    seed:
        Seed of the random steps.
    heave_amplitude, pitch_amplitude:
        Heave force (N) and pitch moment (N m) amplitudes.
    kp, kd, pitch_kp, pitch_ki:
        The PD (stiffer than the paper's, so that the vehicle stays in the pool).
    """

    def __init__(self, env: Any, excitation: str, seed: int, heave_amplitude: float = 30.0,
                 pitch_amplitude: float = 2.0, kp: float = 60.0, kd: float = 180.0,
                 pitch_kp: float = 5.0, pitch_ki: float = 2.0) -> None:  # fmt: skip
        from rov_gym.baselines.linearize import pitch_allocation
        from rov_gym.baselines.pd import PDAgent

        if excitation not in ("prbs", "chirp"):
            raise SysIdError(f"excitation must be 'prbs' or 'chirp', got {excitation!r}")
        self.pd = PDAgent(env, kp=kp, kd=kd, pitch_kp=pitch_kp, pitch_ki=pitch_ki,
                          pitch_limit=10.0)  # fmt: skip
        self.config = self.pd.config
        self.excitation = excitation
        u = getattr(env, "unwrapped", env)
        n = int(u.config.n_steps)
        dt = self.config.control_period
        rng = np.random.default_rng(seed)
        t = dt * np.arange(n)
        if excitation == "prbs":
            self.heave = heave_amplitude * self._telegraph(rng, n, dt)
            self.moment = pitch_amplitude * self._telegraph(rng, n, dt)
        else:
            T = max(t[-1], dt)
            self.heave = heave_amplitude * np.sin(self._sweep_phase(t, T, 0.02, 0.5))
            self.moment = pitch_amplitude * np.sin(self._sweep_phase(t, T, 0.5, 0.03))
        self._heave_split = self.pd._heave
        self._pitch_split = np.zeros(4)
        self._pitch_split[[2, 3]] = pitch_allocation(self.config.vehicle)
        self.k = 0

    @staticmethod
    def _telegraph(rng: np.random.Generator, n: int, dt: float) -> np.ndarray:
        out = np.zeros(n)
        i = 0
        while i < n:
            hold = int(rng.uniform(0.5, 3.0) / dt) + 1
            out[i : i + hold] = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0)
            i += hold
        return out

    @staticmethod
    def _sweep_phase(t: np.ndarray, duration: float, f0: float, f1: float) -> np.ndarray:
        rate = math.log(f1 / f0) / duration
        return 2.0 * math.pi * f0 * (np.exp(rate * t) - 1.0) / rate

    def reset(self) -> None:
        self.pd.reset()
        self.k = 0

    def predict(self, obs: np.ndarray, *args: Any, **kwargs: Any) -> tuple[np.ndarray, None]:
        k = min(self.k, self.heave.size - 1)
        thrust = self.pd.thrust(np.asarray(obs, float))
        thrust = thrust + self._heave_split * self.heave[k] + self._pitch_split * self.moment[k]
        self.k += 1
        return self.config.action(thrust), None


#: The dive of the excitation episodes: deeper than the paper's, so that the excitation's
#: excursions stay in the pool; the scenario's plant and sensors are kept.
EXCITATION_DIVE = {"start_depth": 1.5, "end_depth": 3.5, "start_time": 5.0, "duration": 40.0,
                   "blend_time": 10.0}  # fmt: skip


def log_episodes(scenario: str, seeds: Sequence[int], excitation: str, folder: Path,
                 **env_overrides: Any) -> list[Path]:  # fmt: skip
    """Run and log one excited episode per seed of ``scenario`` into ``folder``."""
    from rov_gym.scenarios import get_scenario, merge_kwargs

    sc = get_scenario(scenario)
    kwargs = merge_kwargs(sc.env_kwargs, {"trajectory": EXCITATION_DIVE, **env_overrides})
    from rov_gym.env import PoseiBoTDepthEnv

    env = PoseiBoTDepthEnv(**kwargs)
    paths = []
    for seed in seeds:
        agent = ExcitedPD(env, excitation, seed=int(seed) + 7919)
        rec = TraceRecorder(env, kwargs, {"agent": f"pd+{excitation}", "scenario": scenario,
                                          "excitation": excitation})  # fmt: skip
        obs, info = env.reset(seed=int(seed))
        agent.reset()
        rec.start(obs, info, int(seed))
        while True:
            action, _ = agent.predict(obs)
            obs, reward, term, trunc, info = env.step(action)
            rec.step(action, obs, reward, term, info)
            if term or trunc:
                break
        paths.append(write_trace(folder / f"episode_{int(seed):04d}.npz", rec.trace()))
    return paths


# ======================================================================== regressor
#: Parameters of each equation, in column order: (name, what, unit).
HEAVE_PARAMS = (
    ("Z_wdot", "heave added mass (SNAME sign, <= 0)", "kg"),
    ("Z_w", "linear heave damping", "N s/m"),
    ("Z_w|w|", "quadratic heave damping", "N s^2/m^2"),
    ("B_minus_W", "buoyancy minus weight", "N"),
)
PITCH_PARAMS = (
    ("M_qdot", "pitch added inertia (SNAME sign, <= 0)", "kg m^2"),
    ("M_q", "linear pitch damping", "N m s"),
    ("M_q|q|", "quadratic pitch damping", "N m s^2"),
    ("K_theta", "metacentric (pitch restoring) stiffness -z_B B = BG B", "N m/rad"),
    ("x_B_B", "pitch moment of a longitudinal buoyancy offset x_B B", "N m"),
)
THRUST_PARAMS = (("thrust_gain", "produced / commanded thrust", "1"),)


def _trapz(f: np.ndarray, dt: float) -> np.ndarray:
    return 0.5 * dt * (f[:-1] + f[1:])


def thrust_integral(tr: Trace) -> np.ndarray:
    """``(n, 4)``: the integral over each step of the produced thrust (N s), as the env's RK4
    sees it (composite Simpson per substep of the exact lag, rebuilt from the produced
    thrust at both ends of the step)."""
    dt, tc, ns = tr.control_period, tr.time_constant, max(1, tr.substeps)
    t0, t1 = tr.thrust[:-1], tr.thrust[1:]
    if tc <= 0.0:
        return dt * t1
    e = math.exp(-dt / tc)
    target = (t1 - e * t0) / (1.0 - e)  # g * command
    h = dt / ns
    total = np.zeros_like(t0)
    for i in range(ns):
        a, m, b = (math.exp(-t / tc) for t in (i * h, (i + 0.5) * h, (i + 1) * h))
        total += h / 6.0 * (6.0 * target + (t0 - target) * (a + 4.0 * m + b))
    return total


@dataclass
class Regression:
    """The stacked rows of one equation, ``y = X a + error``.

    For heave and pitch the equation is solved for the velocity increment (the equation
    error is then the unmodelled force over the step, independent of the regressors): the
    coefficients ``a`` are the inverse of the mass (or inertia) and the other parameters
    divided by it; :func:`fossen_parameters` maps them back.
    """

    names: tuple
    """The physical parameters the coefficients determine, in column order."""
    x: np.ndarray
    y: np.ndarray
    known_mass: float
    """Rigid-body mass or inertia ``m`` (``a_0 = 1 / (m - added)``); 0 for the thrust gain."""
    typical: np.ndarray
    """Nominal magnitude of each coefficient: the excitation test weighs the columns by it."""


def regressors(traces: Sequence[Trace], added_factor: float = 1.0) -> dict[str, Regression]:
    """The heave, pitch and thrust regressions of the logs (module docstring).

    Heave: ``Δw = a_0 (∫Z_T + ∫C_h) - a_1 ∫w - a_2 ∫|w|w - a_3 ∫cos(theta)cos(phi)`` with
    ``a_0 = 1 / (m - Z_wdot)``, ``a_j = a_0 [Z_w, Z_w|w|, B - W]``; ``C_h`` the Coriolis terms.
    Pitch: ``Δq = b_0 ∫M' - b_1 ∫q - b_2 ∫|q|q - b_3 ∫sin(theta) + b_4 ∫cos(theta)cos(phi)``
    with ``b_0 = 1 / (I_y - M_qdot)``, ``b_j = b_0 [M_q, M_q|q|, -z_B B, x_B B]``, and ``M'``
    the thrust moment less the known inertial cross terms. The small Coriolis and Munk
    terms use the nominal added mass times ``added_factor``.
    """
    heave_x, heave_y, pitch_x, pitch_y, thr_x, thr_y = [], [], [], [], [], []
    masses = set()
    for tr in traces:
        v = tr.vehicle
        dt = tr.control_period
        s = tr.states
        phi, theta = s[:, 3], s[:, 4]
        u, vv, w, p, q, r = (s[:, i] for i in range(6, 12))
        m = v.mass
        xa0, ya0, za0, ka0, ma0, na0 = (-a * added_factor for a in v.added_mass)
        lmap = v.thrust_map
        tint = thrust_integral(tr)
        cc = np.cos(theta) * np.cos(phi)
        cross_h = q * (m + xa0) * u - p * (m + ya0) * vv
        heave_y.append(np.diff(w))
        heave_x.append(np.column_stack([
            tint @ lmap[2] + _trapz(cross_h, dt), -_trapz(w, dt), -_trapz(np.abs(w) * w, dt),
            -_trapz(cc, dt),
        ]))  # fmt: skip
        jmat = np.asarray(v.inertia, float) + np.diag([ka0, ma0, na0])
        iy = float(v.inertia[1][1])
        masses.add((m, iy))
        nu2 = np.column_stack([p, q, r])
        h1, h3 = nu2 @ jmat[0], nu2 @ jmat[2]
        cross_p = r * h1 - p * h3 + (xa0 - za0) * w * u
        moment = (tint @ lmap[4] - jmat[1, 0] * np.diff(p) - jmat[1, 2] * np.diff(r)
                  - _trapz(cross_p, dt))  # fmt: skip
        pitch_y.append(np.diff(q))
        pitch_x.append(np.column_stack([
            moment, -_trapz(q, dt), -_trapz(np.abs(q) * q, dt), -_trapz(np.sin(theta), dt),
            _trapz(cc, dt),
        ]))  # fmt: skip
        cmd = tr.commands()
        tc = tr.time_constant
        e = math.exp(-dt / tc) if tc > 0.0 else 0.0
        for j in (2, 3):
            keep = np.abs(cmd[:, j]) > 1e-9
            thr_y.append((tr.thrust[1:, j] - e * tr.thrust[:-1, j])[keep])
            thr_x.append(((1.0 - e) * cmd[:, j])[keep, None])
    if len(masses) > 1:
        raise SysIdError("the logs were made with vehicles of different mass or inertia")
    m, iy = masses.pop()
    nom = nominal_parameters(traces[0].vehicle)
    mh, mp = m - nom["Z_wdot"], iy - nom["M_qdot"]
    heave_typ = np.array([1.0, nom["Z_w"], nom["Z_w|w|"], abs(nom["B_minus_W"])]) / mh
    pitch_typ = np.array([1.0, nom["M_q"], nom["M_q|q|"], nom["K_theta"],
                          0.05 * nom["K_theta"]]) / mp  # fmt: skip
    return {
        "heave": Regression(tuple(n for n, _, _ in HEAVE_PARAMS), np.vstack(heave_x),
                            np.concatenate(heave_y), m, heave_typ),
        "pitch": Regression(tuple(n for n, _, _ in PITCH_PARAMS), np.vstack(pitch_x),
                            np.concatenate(pitch_y), iy, pitch_typ),
        "thrust": Regression(("thrust_gain",), np.vstack(thr_x) if thr_x else np.zeros((0, 1)),
                             np.concatenate(thr_y) if thr_y else np.zeros(0), 0.0,
                             np.ones(1)),
    }  # fmt: skip


#: What each parameter needs to be identifiable (for the rank-deficiency message).
NEEDS = {
    "Z_wdot": "heave accelerations (a changing heave force)",
    "Z_w": "a range of heave speeds",
    "Z_w|w|": "a range of heave speeds",
    "B_minus_W": "heave motion against which the constant force is told apart",
    "M_qdot": "pitch accelerations (a changing differential T3/T4 force)",
    "M_q": "a range of pitch rates",
    "M_q|q|": "a range of pitch rates",
    "K_theta": "pitch angles away from level",
    "x_B_B": "pitch motion against which the constant moment is told apart",
    "thrust_gain": "non-zero thrust commands",
}


@dataclass
class Fit:
    """Least-squares estimate of one equation, with its standard errors and residuals."""

    names: tuple
    theta: np.ndarray
    cov: np.ndarray
    residual_rms: float
    r2: float
    rows: int
    condition: float

    @property
    def se(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))


def least_squares(reg: Regression, equation: str) -> Fit:
    """``theta = argmin ||y - X theta||``, ``cov = s^2 (X^T X)^-1``; refuse a rank-deficient X.

    Excitation test: each column weighed by its coefficient's nominal magnitude
    (``reg.typical``) is what that term contributes to the equation; when the smallest
    singular value of that matrix is below :data:`RANK_TOL` times its largest, some
    combination of terms is not excited (a zero column, or columns that move together).

    Raises
    ------
    SysIdError
        For a rank-deficient regressor: the message names the parameters in the null
        space and what they need.
    """
    x, y = reg.x, reg.y
    npar = x.shape[1]
    if x.shape[0] <= npar:
        raise SysIdError(
            f"too little data for the {equation} equation: {x.shape[0]} rows for {npar} "
            f"parameters ({', '.join(reg.names)})"
        )
    _, sv, vt = np.linalg.svd(x * reg.typical, full_matrices=False)
    if not sv[-1] >= RANK_TOL * sv[0]:
        weak = set()
        for i in np.flatnonzero(~(sv >= RANK_TOL * sv[0])):
            weak |= {reg.names[j] for j in np.flatnonzero(np.abs(vt[i]) > 0.2)}
        raise SysIdError(_deficient(equation, [n for n in reg.names if n in weak]))
    scale = np.linalg.norm(x, axis=0)
    xs = x / scale
    sv = np.linalg.svd(xs, compute_uv=False)
    theta_s, *_ = np.linalg.lstsq(xs, y, rcond=None)
    theta = theta_s / scale
    res = y - x @ theta
    dof = x.shape[0] - npar
    s2 = float(res @ res) / dof
    inv = np.linalg.inv(xs.T @ xs)
    cov = s2 * inv / np.outer(scale, scale)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(res @ res) / ss if ss > 0.0 else 1.0
    return Fit(reg.names, theta, cov, math.sqrt(float(res @ res) / x.shape[0]), r2,
               x.shape[0], float(sv[0] / sv[-1]))  # fmt: skip


def fossen_parameters(fit: Fit, reg: Regression) -> Fit:
    """The physical parameters of a heave or pitch fit (``a`` to Fossen's form), by the delta
    method for their covariance; the thrust fit is returned as it is.

    ``a_0 = 1 / (m - X)`` gives the added term ``X = m - 1 / a_0``; ``a_j = a_0 p_j`` gives
    ``p_j = a_j / a_0``. The residual (a velocity increment) is scaled by ``1 / a_0`` to the
    force impulse it stands for.
    """
    if reg.known_mass == 0.0:
        return fit
    a = fit.theta
    a0 = a[0]
    if not a0 > 0.0:
        raise SysIdError(
            f"the fitted inverse mass of the {reg.names[0][:1]} equation is {a0:.3g} (not "
            "positive): the logs do not determine the heave or pitch dynamics"
        )
    values = np.concatenate([[reg.known_mass - 1.0 / a0], a[1:] / a0])
    jac = np.zeros((a.size, a.size))
    jac[0, 0] = 1.0 / a0**2
    jac[1:, 0] = -a[1:] / a0**2
    jac[1:, 1:] = np.eye(a.size - 1) / a0
    return Fit(fit.names, values, jac @ fit.cov @ jac.T, fit.residual_rms / a0, fit.r2,
               fit.rows, fit.condition)  # fmt: skip


def _deficient(equation: str, names: Sequence[str]) -> str:
    needs = "; ".join(f"{n} needs {NEEDS[n]}" for n in names)
    return (
        f"too little excitation: the {equation} regressor is rank-deficient in "
        f"{', '.join(names)} ({needs}); log excited episodes (--excitation prbs or chirp)"
    )


# ============================================================ parameters and factors
@dataclass
class Identified:
    """The fitted parameters, their factors against the nominal vehicle, and the fits."""

    values: dict
    se: dict
    nominal: dict
    identifiable: dict
    factors: dict
    fits: dict
    vehicle: VehicleParams
    """The identified plant in produced-thrust units (thrust_limit scaled by the gain)."""
    notes: list = field(default_factory=list)


def nominal_parameters(v: VehicleParams) -> dict[str, float]:
    """The nominal values of every identified parameter, in the regressor's signs."""
    return {
        "Z_wdot": v.added_mass[2],
        "Z_w": v.linear_damping[2],
        "Z_w|w|": v.quadratic_damping[2],
        "B_minus_W": v.buoyancy - v.weight,
        "M_qdot": v.added_mass[4],
        "M_q": v.linear_damping[4],
        "M_q|q|": v.quadratic_damping[4],
        "K_theta": -v.center_of_buoyancy[2] * v.buoyancy,
        "x_B_B": v.center_of_buoyancy[0] * v.buoyancy,
        "thrust_gain": v.thrust_gain,
    }


def identify(traces: Sequence[Trace]) -> Identified:
    """Fit every equation on ``traces`` and derive the mismatch factors (module docstring)."""
    if not traces:
        raise SysIdError("no episodes to fit")
    nominal_v = traces[0].vehicle
    for tr in traces[1:]:
        if tr.vehicle != nominal_v:
            raise SysIdError(
                f"{tr.path}: logged with another nominal vehicle than {traces[0].path}"
            )
    # pass 1 with the nominal added mass in the small cross terms, pass 2 with it scaled by
    # the heave fit's factor (the Munk moment (X_udot - Z_wdot) w u reaches 1-2 N m)
    factor = 1.0
    for _ in range(2):
        regs = regressors(traces, factor)
        fits = {eq: fossen_parameters(least_squares(reg, eq), reg) for eq, reg in regs.items()}
        z_wdot = float(fits["heave"].theta[0])
        factor = z_wdot / nominal_v.added_mass[2] if z_wdot < 0.0 else 1.0
    values, se = {}, {}
    for fit in fits.values():
        for name, th, s in zip(fit.names, fit.theta, fit.se):
            values[name], se[name] = float(th), float(s)
    nominal = nominal_parameters(nominal_v)
    # a parameter is identifiable when its standard error is small against its nominal size
    scale = {k: abs(v) for k, v in nominal.items()}
    scale["x_B_B"] = 0.05 * abs(nominal["K_theta"])  # nominal 0: 5 cm of lever, a gross offset
    identifiable = {k: bool(se[k] <= IDENTIFIABLE_SE * scale[k]) for k in values}
    notes = []
    for k in ("Z_wdot", "M_qdot"):
        if identifiable[k] and values[k] > 0.0:
            identifiable[k] = False
            notes.append(f"{k} came out positive ({values[k]:.3g}): not physical, not used")
    for k in ("Z_w", "Z_w|w|", "M_q", "M_q|q|", "K_theta"):
        if identifiable[k] and values[k] < 0.0:
            identifiable[k] = False
            notes.append(f"{k} came out negative ({values[k]:.3g}): not physical, not used")
    factors = _factors(values, se, fits, nominal, identifiable, nominal_v)
    vehicle = _identified_vehicle(nominal_v, values, identifiable, factors)
    return Identified(values, se, nominal, identifiable, factors, fits, vehicle, notes)


def _factors(values: dict, se: dict, fits: dict, nominal: dict, ok: dict,
             v: VehicleParams) -> dict:  # fmt: skip
    out: dict[str, dict] = {}

    def put(key: str, value: float | None, err: float | None, seen: str, unseen: str) -> None:
        out[key] = {
            "value": None if value is None else float(value),
            "se": None if err is None else float(err),
            "identifiable": value is not None,
            "seen_through": seen,
            "not_seen": unseen,
        }

    # added mass: the heave term (M_qdot is 2.5 % of the pitch inertia: a weak check)
    if ok["Z_wdot"]:
        put("added_mass", values["Z_wdot"] / nominal["Z_wdot"], se["Z_wdot"] / abs(nominal["Z_wdot"]),
            "Z_wdot (heave)", "X_udot, Y_vdot, K_pdot, N_rdot")  # fmt: skip
    else:
        put(
            "added_mass",
            None,
            None,
            "Z_wdot (heave): not identifiable",
            "X_udot, Y_vdot, K_pdot, N_rdot",
        )
    # damping: one factor for the heave and pitch terms, the best linear unbiased combination
    # of their ratios to nominal (generalized least squares with their covariance)
    names = [k for k in ("Z_w", "Z_w|w|", "M_q", "M_q|q|") if ok[k]]
    if names:
        ratios = np.array([values[k] / nominal[k] for k in names])
        cov = np.zeros((len(names), len(names)))
        for i, a in enumerate(names):
            for j, b in enumerate(names):
                fa = "heave" if a.startswith("Z") else "pitch"
                fb = "heave" if b.startswith("Z") else "pitch"
                if fa == fb:
                    fit = fits[fa]
                    ia, ib = fit.names.index(a), fit.names.index(b)
                    cov[i, j] = fit.cov[ia, ib] / (nominal[a] * nominal[b])
        w = np.linalg.solve(cov, np.ones(len(names)))
        value = float(w @ ratios / w.sum())
        put("damping", value, float(1.0 / math.sqrt(w.sum())), ", ".join(names),
            "surge, sway, roll and yaw damping" + (
                "" if len(names) == 4 else
                f"; {', '.join(sorted(set(['Z_w', 'Z_w|w|', 'M_q', 'M_q|q|']) - set(names)))} not identifiable"))  # fmt: skip
    else:
        put("damping", None, None, "no damping term identifiable", "every damping term")
    # buoyancy from B - W and the known weight
    b = v.weight + values["B_minus_W"]
    if ok["B_minus_W"]:
        put("buoyancy", b / v.buoyancy, se["B_minus_W"] / v.buoyancy, "B - W (heave)", "-")
    else:
        put("buoyancy", None, None, "B - W (heave): not identifiable", "-")
    # centre of buoyancy: K_theta = -z_B B, with B from heave
    bg0 = -v.center_of_buoyancy[2]
    if ok["K_theta"] and ok["B_minus_W"] and bg0 != 0.0:
        f = values["K_theta"] / (b * bg0)
        rel = math.hypot(se["K_theta"] / values["K_theta"], se["B_minus_W"] / b)
        put("center_of_buoyancy", f, abs(f) * rel, "z_B from K_theta = -z_B B (pitch) and B (heave)",
            "x_B, y_B (zero nominally; x_B B is fitted as a moment offset)")  # fmt: skip
    else:
        put("center_of_buoyancy", None, None, "K_theta (pitch): not identifiable", "x_B, y_B")
    if ok["thrust_gain"]:
        put("thrust_gain", values["thrust_gain"], se["thrust_gain"],
            "produced against commanded thrust (T3, T4)", "T1, T2 (not commanded in vertical mode)")  # fmt: skip
    else:
        put("thrust_gain", None, None, "not identifiable (no commands)", "-")
    return out


def _identified_vehicle(v: VehicleParams, values: dict, ok: dict, factors: dict) -> VehicleParams:
    """The nominal vehicle with the identified values, in produced-thrust units."""
    fa = factors["added_mass"]["value"] or 1.0
    fd = factors["damping"]["value"] or 1.0
    added = [a * fa for a in v.added_mass]
    if ok["Z_wdot"]:
        added[2] = values["Z_wdot"]
    if ok["M_qdot"]:
        added[4] = values["M_qdot"]
    lin = [d * fd for d in v.linear_damping]
    quad = [d * fd for d in v.quadratic_damping]
    for name, arr, i in (
        ("Z_w", lin, 2),
        ("Z_w|w|", quad, 2),
        ("M_q", lin, 4),
        ("M_q|q|", quad, 4),
    ):
        if ok[name]:
            arr[i] = values[name]
    buoyancy = v.weight + values["B_minus_W"] if ok["B_minus_W"] else v.buoyancy
    cb = list(v.center_of_buoyancy)
    if ok["K_theta"]:
        cb[2] = -values["K_theta"] / buoyancy
    if ok["x_B_B"]:
        cb[0] = values["x_B_B"] / buoyancy
    gain = values["thrust_gain"] if ok["thrust_gain"] else 1.0
    return v.replace(added_mass=tuple(added), linear_damping=tuple(lin),
                     quadratic_damping=tuple(quad), buoyancy=buoyancy,
                     center_of_buoyancy=tuple(cb), thrust_limit=v.thrust_limit * gain,
                     thrust_gain=1.0)  # fmt: skip


# ======================================================================== simulation
@dataclass(frozen=True)
class HeavePitchPlant:
    """The heave and pitch equations of the regressor as a plant (level roll, no surge/sway).

    Integrated by the implicit trapezoidal rule in the state terms and Simpson's rule in
    the thrust, exactly the discretization the regressor uses, so that a log made with it
    is fitted exactly (the identification's own test), and so that validation simulates the
    identified model as it was fitted.
    """

    mass: float
    inertia_y: float
    values: dict
    """Parameters as :func:`nominal_parameters` names them."""
    thrust_map: np.ndarray
    time_constant: float

    @classmethod
    def of(cls, v: VehicleParams, values: Mapping[str, float] | None = None) -> HeavePitchPlant:
        vals = nominal_parameters(v)
        vals.update(values or {})
        return cls(v.mass, float(v.inertia[1][1]), vals, np.asarray(v.thrust_map),
                   v.thruster_time_constant)  # fmt: skip

    def step(self, x: np.ndarray, zint: float, mint: float, dt: float,
             noise: tuple[float, float] = (0.0, 0.0),
             exogenous: tuple | None = None) -> np.ndarray:  # fmt: skip
        """``[z, theta, w, q]`` one step on, for the thrust integrals ``zint``, ``mint`` (N s,
        N m s) and equation noise (impulses, N s and N m s).

        ``exogenous`` (validation on a log): ``(cphi0, cphi1, zx0, zx1)``, the cosine of the
        logged roll at both ends of the step and the logged surge and sway part of the depth
        rate, ``-sin(theta) u + cos(theta) sin(phi) v``, there; default level, no surge or sway.
        The logs' cross-coupling impulses are added to ``zint`` and ``mint`` by the caller.
        """
        p = self.values
        z0, th0, w0, q0 = x
        cphi0, cphi1, zx0, zx1 = (1.0, 1.0, 0.0, 0.0) if exogenous is None else exogenous
        mq = self.inertia_y - p["M_qdot"]
        mz = self.mass - p["Z_wdot"]
        h2 = 0.5 * dt

        def dq(q: float) -> float:
            return (p["M_q"] + p["M_q|q|"] * abs(q)) * q

        def dw(w: float) -> float:
            return (p["Z_w"] + p["Z_w|w|"] * abs(w)) * w

        rest = (mint - h2 * dq(q0) - h2 * p["K_theta"] * math.sin(th0)
                + h2 * p["x_B_B"] * math.cos(th0) * cphi0 + noise[1])  # fmt: skip
        q1 = q0
        for _ in range(50):  # Newton on the implicit pitch step
            th1 = th0 + h2 * (q0 + q1)
            f = (
                mq * (q1 - q0)
                + h2 * dq(q1)
                + h2 * p["K_theta"] * math.sin(th1)
                - h2 * p["x_B_B"] * math.cos(th1) * cphi1
                - rest
            )
            df = (
                mq
                + h2 * (p["M_q"] + 2.0 * p["M_q|q|"] * abs(q1))
                + h2 * h2 * (p["K_theta"] * math.cos(th1) + p["x_B_B"] * math.sin(th1) * cphi1)
            )
            step = f / df
            q1 -= step
            if abs(step) < 1e-15 * (1.0 + abs(q1)):
                break
        th1 = th0 + h2 * (q0 + q1)
        c0, c1 = math.cos(th0) * cphi0, math.cos(th1) * cphi1
        rest = zint - h2 * dw(w0) - h2 * p["B_minus_W"] * (c0 + c1) + noise[0]
        w1 = w0
        for _ in range(50):
            f = mz * (w1 - w0) + h2 * dw(w1) - rest
            df = mz + h2 * (p["Z_w"] + 2.0 * p["Z_w|w|"] * abs(w1))
            step = f / df
            w1 -= step
            if abs(step) < 1e-15 * (1.0 + abs(w1)):
                break
        z1 = z0 + h2 * (c0 * w0 + zx0 + c1 * w1 + zx1)
        return np.array([z1, th1, w1, q1])

    def thrust_integrals(self, t0: np.ndarray, command: np.ndarray, dt: float,
                         substeps: int = 1) -> tuple[np.ndarray, float, float]:  # fmt: skip
        """Produced thrust at the end of a step from ``t0`` (produced, N) under ``command``
        (produced units), and the heave and pitch integrals over it (Simpson per substep)."""
        tc = self.time_constant
        if tc <= 0.0:
            tint = dt * command
            t1 = command.copy()
        else:
            h = dt / substeps
            tint = np.zeros(4)
            for i in range(substeps):
                a, m, b = (math.exp(-t / tc) for t in (i * h, (i + 0.5) * h, (i + 1) * h))
                tint += h / 6.0 * (6.0 * command + (t0 - command) * (a + 4.0 * m + b))
            t1 = command + (t0 - command) * math.exp(-dt / tc)
        return t1, float(self.thrust_map[2] @ tint), float(self.thrust_map[4] @ tint)


def _exogenous(tr: Trace, added_factor: float) -> tuple[np.ndarray, ...]:
    """Per step of a log: the cross-coupling impulses of heave (N s) and pitch (N m s) and the
    logged roll cosine and surge/sway depth rate at both ends (what :func:`simulate` takes
    from the log: the heave-pitch model does not predict surge, sway, roll and yaw)."""
    reg = regressors([tr], added_factor)
    lmap = tr.vehicle.thrust_map
    tint = thrust_integral(tr)
    heave_cross = reg["heave"].x[:, 0] - tint @ lmap[2]
    pitch_cross = reg["pitch"].x[:, 0] - tint @ lmap[4]
    s = tr.states
    phi, theta, u, v = s[:, 3], s[:, 4], s[:, 6], s[:, 7]
    zx = -np.sin(theta) * u + np.cos(theta) * np.sin(phi) * v
    return heave_cross, pitch_cross, np.cos(phi), zx


def simulate(plant: HeavePitchPlant, tr: Trace, start: int = 0, steps: int | None = None,
             gain: float = 1.0, exogenous: tuple | None = None) -> np.ndarray:  # fmt: skip
    """``[z, theta, w, q]`` of ``plant`` driven by the log's commands (times ``gain``) from the
    logged state at ``start``, for ``steps`` steps (default: to the end); ``(steps + 1, 4)``.

    ``exogenous`` (from :func:`_exogenous`): the logged surge, sway, roll and yaw motion and
    cross-coupling, taken from the log; default none (level, no surge or sway).
    """
    n = tr.steps - start if steps is None else steps
    cmd = tr.commands() * gain
    s = tr.states[start]
    x = np.array([s[2], s[4], s[8], s[10]])
    t = tr.thrust[start].copy()  # produced thrust now
    out = [x]
    for k in range(start, start + n):
        t, zint, mint = plant.thrust_integrals(t, cmd[k], tr.control_period, tr.substeps)
        exo = None
        if exogenous is not None:
            hc, pc, cphi, zx = exogenous
            zint, mint = zint + hc[k], mint + pc[k]
            exo = (cphi[k], cphi[k + 1], zx[k], zx[k + 1])
        x = plant.step(x, zint, mint, tr.control_period, exogenous=exo)
        out.append(x)
    return np.array(out)


def synthetic_log(values: Mapping[str, float], steps: int = 600, seed: int = 0,
                  noise: tuple[float, float] = (0.0, 0.0), excitation: bool = True,
                  control_period: float = 0.1,
                  vehicle: VehicleParams | None = None) -> dict[str, Any]:  # fmt: skip
    """A log of :class:`HeavePitchPlant` with known parameters ``values``, in the log format.

    A PD on the true depth and pitch holds the vehicle at 2.5 m; with ``excitation`` random
    steps in heave force and pitch moment excite it. ``noise`` is the standard deviation of a
    random force and moment impulse per step (N s, N m s): equation error, which least
    squares' standard errors describe. The true state has ``z, theta, w, q`` only.
    """
    from rov_gym.baselines.linearize import heave_allocation, pitch_allocation

    v = vehicle or VehicleParams()
    plant = HeavePitchPlant.of(v, values)
    gain = plant.values["thrust_gain"]
    rng = np.random.default_rng(seed)
    dt, limit = control_period, v.thrust_limit
    a_z, a_m = np.zeros(4), np.zeros(4)
    a_z[[2, 3]], a_m[[2, 3]] = heave_allocation(v), pitch_allocation(v)
    trim = a_z * plant.values["B_minus_W"] / gain  # the heave force that cancels B - W
    heave = 30.0 * ExcitedPD._telegraph(rng, steps, dt) if excitation else np.zeros(steps)
    moment = 6.0 * ExcitedPD._telegraph(rng, steps, dt) if excitation else np.zeros(steps)
    x = np.array([2.5, 0.0, 0.0, 0.0])
    t = gain * trim.copy()  # produced, starting at trim
    states, thrusts, actions = [], [t.copy()], []
    for k in range(steps):
        states.append(x)
        force = 60.0 * (2.5 - x[0]) - 180.0 * x[2] + heave[k]
        mom = -20.0 * x[1] - 10.0 * x[3] + moment[k]
        cmd = np.clip(trim + a_z * force + a_m * mom, -limit, limit)
        actions.append(cmd[2:4] / limit)
        t, zint, mint = plant.thrust_integrals(t, gain * cmd, dt)
        nz = noise[0] * rng.standard_normal() if noise[0] else 0.0
        nm = noise[1] * rng.standard_normal() if noise[1] else 0.0
        x = plant.step(x, zint, mint, dt, (nz, nm))
        thrusts.append(t.copy())
    states.append(x)
    full = np.zeros((steps + 1, 12))
    full[:, [2, 4, 8, 10]] = np.array(states)
    thrusts = np.array(thrusts)
    time = dt * np.arange(1, steps + 1)
    meta = {
        "format": LOG_FORMAT,
        "format_version": LOG_FORMAT_VERSION,
        "seed": seed,
        "n_steps": steps,
        "steps": steps,
        "terminated": False,
        "termination_reason": "",
        "start": {"time": 0.0, "depth": 2.5, "depth_ref": 2.5, "thrust": thrusts[0].tolist()},
        "env_kwargs": {"control_period": control_period, "episode_duration": steps * dt},
        "control_period": control_period,
        "substeps": 1,
        "actuation_delay": 0.0,
        "action_mode": "vertical",
        "thrust_limit": limit,
        "thruster_time_constant": v.thruster_time_constant,
        "agent": "synthetic",
        "scenario": "synthetic",
    }
    return {
        "time": time,
        "depth": full[1:, 2],
        "depth_ref": np.full(steps, 2.5),
        "pitch": full[1:, 4],
        "thrust": thrusts[1:],
        "actions": np.array(actions),
        "rewards": np.zeros(steps),
        "observations": np.zeros((steps + 1, 33)),
        "states": full,
        "meta": meta,
    }


def validate(ident: Identified, traces: Sequence[Trace], horizon: int = 20) -> dict[str, Any]:
    """Depth (and pitch) errors of the identified and the nominal model on held-out logs.

    ``open_loop``: the model driven by the logged commands over the whole episode from the
    logged initial state; ``ahead``: ``horizon`` steps (the MPC's 2 s) from every 10th
    logged state. RMS over all steps and episodes. The surge, sway, roll and yaw motion
    (and the small couplings through them) are taken from the log.
    """
    if not traces:
        return {"episodes": 0}
    v0 = traces[0].vehicle
    models = {
        "identified": (HeavePitchPlant.of(v0, ident.values), ident.values["thrust_gain"]),
        "nominal": (HeavePitchPlant.of(v0), 1.0),
    }
    out: dict[str, Any] = {"episodes": len(traces), "horizon_steps": horizon,
                           "files": [str(t.path.name) for t in traces]}  # fmt: skip
    factors = {"identified": ident.values["Z_wdot"] / v0.added_mass[2], "nominal": 1.0}
    for label, (plant, gain) in models.items():
        ol_z, ol_th, ah_z = [], [], []
        for tr in traces:
            exo = _exogenous(tr, factors[label])
            sim = simulate(plant, tr, gain=gain, exogenous=exo)
            ol_z.append(sim[:, 0] - tr.states[:, 2])
            ol_th.append(sim[:, 1] - tr.states[:, 4])
            for k in range(0, tr.steps - horizon, 10):
                s = simulate(plant, tr, start=k, steps=horizon, gain=gain, exogenous=exo)
                ah_z.append(s[-1, 0] - tr.states[k + horizon, 2])
        out[label] = {
            "depth_rms_open_loop": float(np.sqrt(np.mean(np.concatenate(ol_z) ** 2))),
            "pitch_rms_open_loop_deg": float(np.degrees(np.sqrt(np.mean(np.concatenate(ol_th) ** 2)))),
            "depth_rms_ahead": float(np.sqrt(np.mean(np.square(ah_z)))),
        }  # fmt: skip
    return out


# ============================================================================ output
def identified_document(ident: Identified, validation: dict, info: Mapping[str, Any]) -> dict:
    """``identified.json`` as a dict (parameters, factors, fits, validation, vehicle)."""
    from dataclasses import asdict

    units = {n: (what, unit) for n, what, unit in HEAVE_PARAMS + PITCH_PARAMS + THRUST_PARAMS}
    params = {}
    for name, value in ident.values.items():
        nom = ident.nominal[name]
        params[name] = {
            "value": value,
            "se": ident.se[name],
            "nominal": nom,
            "ratio_to_nominal": value / nom if nom != 0.0 else None,
            "identifiable": ident.identifiable[name],
            "what": units[name][0],
            "unit": units[name][1],
        }
    fits = {
        eq: {"rows": f.rows, "residual_rms": f.residual_rms, "r2": f.r2,
             "condition_number": f.condition,
             "residual_unit": {"heave": "N s", "pitch": "N m s", "thrust": "N"}[eq]}
        for eq, f in ident.fits.items()
    }  # fmt: skip
    return {
        "format": IDENTIFIED_FORMAT,
        "format_version": IDENTIFIED_VERSION,
        **dict(info),
        "regressor": "Fossen's heave and pitch equations integrated over each step, with the "
        "true state (info['state']) and the produced thrust (info['thrust']) of "
        "the logs; linear least squares per equation",
        "factors": ident.factors,
        "parameters": params,
        "not_identifiable": sorted(k for k, ok in ident.identifiable.items() if not ok),
        "notes": ident.notes,
        "fit": fits,
        "validation": validation,
        "vehicle_units": "produced thrust: thrust_limit is the thrusters' limit times the "
        "identified thrust gain, thrust_gain is 1",
        "vehicle": json.loads(json.dumps(asdict(ident.vehicle))),
    }


def vehicle_from_identified(path: str | os.PathLike) -> VehicleParams:
    """The identified plant of an ``identified.json`` (or its folder), for an MPC's model.

    In produced-thrust units (module docstring of :mod:`rov_gym.baselines.offset_free`).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "identified.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SysIdError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise SysIdError(f"{path} line {exc.lineno}: not valid JSON ({exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("format") != IDENTIFIED_FORMAT:
        raise SysIdError(f"{path}: not an identified.json written by rov-sysid")
    if doc.get("format_version") != IDENTIFIED_VERSION:
        raise SysIdError(f"{path}: format version {doc.get('format_version')!r}, this reads "
                         f"{IDENTIFIED_VERSION}")  # fmt: skip
    try:
        return VehicleParams.from_mapping(doc["vehicle"])
    except (KeyError, TypeError, ValueError) as exc:
        raise SysIdError(f"{path}: its 'vehicle' is not a valid vehicle: {exc}") from None


def summary(doc: Mapping[str, Any]) -> str:
    """A short text table of the factors, the fits and the validation."""
    lines = ["factor               value     se        seen through"]
    for key, f in doc["factors"].items():
        if f["value"] is None:
            lines.append(f"{key:20s} not identifiable ({f['seen_through']})")
        else:
            lines.append(f"{key:20s} {f['value']:<9.4f} {f['se']:<9.2g} {f['seen_through']}")
    lines.append("parameter            value        se         nominal")
    for key, p in doc["parameters"].items():
        flag = "" if p["identifiable"] else "  (not identifiable)"
        lines.append(f"{key:20s} {p['value']:<12.5g} {p['se']:<10.3g} {p['nominal']:<10.5g}{flag}")
    for eq, f in doc["fit"].items():
        lines.append(f"fit {eq:6s}: {f['rows']} rows, residual RMS {f['residual_rms']:.3g} "
                     f"{f['residual_unit']}, R^2 {f['r2']:.6f}")  # fmt: skip
    val = doc["validation"]
    if val.get("episodes"):
        for label in ("identified", "nominal"):
            v = val[label]
            lines.append(
                f"validation {label:10s}: depth RMS open loop {v['depth_rms_open_loop']:.4g} m, "
                f"{val['horizon_steps']} steps ahead {v['depth_rms_ahead']:.4g} m, pitch RMS "
                f"open loop {v['pitch_rms_open_loop_deg']:.3g} deg ({val['episodes']} held-out)"
            )
    return "\n".join(lines)


# ============================================================================== CLI
class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit status 2
        raise SysIdError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="rov-sysid",
        description="Identify PoseiBoT's heave and pitch parameters from logged episodes "
                    "(docs/baselines.md, 'System identification').",
    )  # fmt: skip
    p.add_argument("--scenario", required=True, help="leaderboard scenario (e.g. mismatch)")
    p.add_argument("--episodes", type=int, required=True, help="episodes to fit on (>= 1)")
    p.add_argument("--excitation", required=True, choices=EXCITATIONS,
                   help="prbs or chirp: log excited episodes around a stabilising PD; "
                        "leaderboard-traces: read the logs under --traces")  # fmt: skip
    p.add_argument("--out", required=True, help="output folder (refused if non-empty)")
    p.add_argument("--traces", help="folder of logs for --excitation leaderboard-traces")
    p.add_argument("--validation-episodes", type=int, default=2,
                   help="held-out episodes for the validation (default 2)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="first seed of the logged episodes")
    p.add_argument(
        "--control-period",
        type=float,
        default=None,
        help="control period (s) the logs must have (default: the scenario's)",
    )
    p.add_argument("--force", action="store_true", help="replace a non-empty --out")
    return p


def _check_out(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise SysIdError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise SysIdError(f"--out {out} exists and is not empty; pass --force to replace it")


def _publish(tmp: Path, out: Path) -> None:
    """Move the finished ``tmp`` folder to ``out`` (replacing it), each step a rename."""
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Everything ``rov-sysid`` does for parsed ``args``; returns the identified document."""
    from rov_gym.scenarios import UnknownScenarioError, get_scenario

    try:
        sc = get_scenario(args.scenario)
    except UnknownScenarioError as exc:
        raise SysIdError(str(exc)) from None
    if args.episodes < 1:
        raise SysIdError(f"--episodes must be >= 1, got {args.episodes}")
    if args.validation_episodes < 0:
        raise SysIdError(f"--validation-episodes must be >= 0, got {args.validation_episodes}")
    asked = args.control_period
    if asked is None:
        asked = float(sc.env_kwargs.get("control_period", 0.1))
    if not (asked > 0.0 and math.isfinite(asked)):
        raise SysIdError(f"--control-period must be a number > 0 s, got {asked}")
    if sc.env_kwargs.get("current"):
        raise SysIdError(
            f"scenario {sc.name!r} has a water current; the regressor uses the body velocity, "
            "not the velocity relative to the water: identify in still water"
        )
    out = Path(args.out)
    _check_out(out, args.force)
    if args.excitation == "leaderboard-traces":
        if not args.traces:
            raise SysIdError("--excitation leaderboard-traces needs --traces DIR")
    elif args.traces:
        raise SysIdError(f"--traces is read only with --excitation leaderboard-traces, "
                         f"not {args.excitation}")  # fmt: skip
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        total = args.episodes + args.validation_episodes
        if args.excitation == "leaderboard-traces":
            paths = find_traces(args.traces, sc.name)
            if len(paths) < total:
                raise SysIdError(
                    f"--traces {args.traces}: {len(paths)} logs of scenario {sc.name!r}, "
                    f"{args.episodes} + {args.validation_episodes} (validation) needed"
                )
            paths = paths[:total]
        else:
            overrides = {} if args.control_period is None else {"control_period": asked}
            paths = log_episodes(sc.name, range(args.seed, args.seed + total), args.excitation,
                                 tmp / "logs", **overrides)  # fmt: skip
        traces = [read_trace(p) for p in paths]
        for tr in traces:
            if abs(tr.control_period - asked) > 1e-9 * asked:
                raise SysIdError(
                    f"{tr.path}: logged with control_period {tr.control_period} s, but "
                    f"{asked} s was asked (--control-period, default the scenario's)"
                )
        fit_on, held_out = traces[: args.episodes], traces[args.episodes :]
        ident = identify(fit_on)
        validation = validate(ident, held_out)
        info = {
            "scenario": sc.name,
            "excitation": args.excitation,
            "control_period": asked,
            "episodes": [str(t.path.name) for t in fit_on],
            "early_terminations": sum(bool(t.meta.get("terminated")) for t in traces),
        }
        doc = identified_document(ident, validation, info)
        atomic_write_json(tmp / "identified.json", doc)
        atomic_write_text(tmp / "summary.txt", summary(doc) + "\n")
        _publish(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    """``rov-sysid``: exit status 0, or 2 with a one-line error (no traceback)."""
    try:
        args = _parser().parse_args(argv)
        doc = run(args)
    except SysIdError as exc:
        print(f"rov-sysid: error: {exc}", file=sys.stderr)
        return 2
    except (OSError, ValueError, TypeError) as exc:
        print(f"rov-sysid: error: {type(exc).__name__}: {exc}".replace("\n", " "), file=sys.stderr)
        return 2
    print(summary(doc))
    print(f"wrote {Path(args.out) / 'identified.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
