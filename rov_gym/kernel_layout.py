"""The compiled kernel's memory layout as data: every float the kernel reads or writes, by name.

The kernel (:mod:`rov_gym.kernel`) works on flat float64 rows, for speed: numba unboxes
each array argument on every call, so a few flat arrays beat many named ones. Where
each quantity sits in those rows is written once, here, as four ordered tables of
``(name, size, meaning)`` (:data:`PLANT`, :data:`STATE`, :data:`OUT`, :data:`TASK`);
the offsets ``P_<name>``, ``S_<name>``, ``O_<name>`` and ``C_<name>`` and the row
lengths ``N_PLANT``, ``N_SIM``, ``N_OUT`` are generated from them, fields laid out
one after another in table order. The two packers that fill the constant rows,
:func:`plant_vector` (from a :class:`~rov_gym.vehicle.VehicleParams`) and
:func:`task_constants` (from a :class:`~rov_gym.config.TaskConfig`), stand beside the
tables; this module imports no numba, so the configuration can use it without
compiling anything.

Adding a quantity: add a row to its table (the offsets after it move by its size,
everywhere at once), fill it in the packer, read it in the kernel by its name.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rov_gym import obs
from rov_gym.vehicle import VehicleParams

#: Steps of random draws taken from a sub-env's generator at once.
BLOCK = 64
#: Standard normals per step: 4 pressure sensors, 3 attitude, 3 velocities, 3 rates.
N_NORMALS = 13
#: Standard normals per step with a Gauss-Markov current (3 more, one per component).
N_NORMALS_GM = 16
#: Uniforms per step with faulty pressure sensors: 4 fault decisions, 4 corrupt values.
N_UNIFORMS = 8

#: The plant constants :func:`rov_gym.kernel.derivative` reads (one row per plant).
PLANT = (
    ("M", 1, "mass m (kg)"),
    ("XA", 1, "-X_udot (kg): translational added mass"),
    ("YA", 1, "-Y_vdot (kg)"),
    ("ZA", 1, "-Z_wdot (kg)"),
    ("ZY", 1, "za - ya: a Munk-moment coefficient"),
    ("XZ", 1, "xa - za"),
    ("YX", 1, "ya - xa"),
    ("J", 9, "I_G + diag(-K_pdot, -M_qdot, -N_rdot) (kg m^2), row-major"),
    ("R", 9, "the inverse of J, row-major"),
    ("IM", 3, "1 / (m + xa), 1 / (m + ya), 1 / (m + za)"),
    ("DL", 6, "linear damping magnitudes"),
    ("DQ", 6, "quadratic damping magnitudes"),
    ("WMB", 1, "W - B (N)"),
    ("XBB", 1, "x_B B (N m)"),
    ("YBB", 1, "y_B B (N m)"),
    ("ZBB", 1, "z_B B (N m)"),
    ("GL", 24, "thrust gain times the thrust map L, row-major 6 x 4"),
    ("GAIN", 1, "thrust gain"),
)
#: One sub-env's row of state (``sim[i]``).
STATE = (
    ("X", 12, "true state x y z phi theta psi u v w p q r"),
    ("THRUST", 4, "lagged command T1..T4 (N), before the thrust gain"),
    ("LAST", 4, "last (clipped) action, the first n_act used"),
    ("READINGS", 4, "the pressure sensors' last readings (m)"),
    ("GM", 3, "Gauss-Markov part of the current (m/s)"),
    ("CURRENT", 3, "earth-frame current now (m/s)"),
)
#: One sub-env's outcome of a step (``out[i]``).
OUT = (
    ("REWARD", 1, "reward of the step"),
    ("TERMINATED", 1, "1: the episode ended in a terminal state"),
    ("TRUNCATED", 1, "1: the episode reached its last step"),
    ("REASON", 1, "termination code, index into REASONS (0: none; -1: action refused)"),
    ("CLIPPED", 1, "1: the action was clipped to [-1, 1]"),
)
#: The task's constants (``cfg``); integers are held as floats (exact). The last
#: field, ``DECAYS``, has 3 entries per RK4 substep (:func:`n_cfg`).
TASK = (
    ("H", 1, "physics step h = control_period / substeps (s)"),
    ("DECAY_END", 1, "exp(-control_period / t_T): thruster lag over one period"),
    ("LIMIT", 1, "thrust limit (N): action 1 asks for this"),
    ("WZ", 1, "reward weight of the depth error (1/m^2)"),
    ("WTH", 1, "reward weight of the pitch (1/deg^2)"),
    ("WT", 1, "reward weight of the thrust (1/N^2)"),
    ("POOL", 1, "pool depth (m)"),
    ("PENALTY", 1, "cost charged per remaining step on termination"),
    ("NONFINITE", 1, "cost of a step that made the state non-finite"),
    ("GM_DECAY", 1, "Gauss-Markov current: exp(-dt / T)"),
    ("GM_DRIVE", 1, "Gauss-Markov current: s sqrt(1 - decay^2)"),
    ("VN", 1, "constant part of the earth-frame current, north (m/s)"),
    ("VE", 1, "east (m/s)"),
    ("VD", 1, "down (m/s)"),
    ("SD", 1, "pressure sensor noise std (m)"),
    ("BIAS", 1, "pressure sensor bias (m)"),
    ("RES", 1, "pressure sensor resolution (m)"),
    ("TOP", 1, "pressure sensor range (m)"),
    ("DROP", 1, "dropout rate"),
    ("BAD", 1, "dropout + corrupt rate"),
    ("SA", 1, "attitude noise std (rad)"),
    ("PB", 1, "pitch bias (rad)"),
    ("SR", 1, "rate noise std (rad/s)"),
    ("SV", 1, "velocity noise std (m/s)"),
    ("OBS_Z_LO", 1, "lower bound of the depth observation (m)"),
    ("OBS_Z_HI", 1, "upper bound of the depth observation (m)"),
    ("OBS_V", 1, "bound of the velocity observations (m/s)"),
    ("OBS_R", 1, "bound of the rate observations (rad/s)"),
    ("SUBSTEPS", 1, "RK4 steps per control period"),
    ("NSTEPS", 1, "steps of an episode"),
    ("PREVIEW", 1, "future reference points in the observation"),
    ("DELAY", 1, "control periods from an action to the thrusters"),
    ("NACT", 1, "action size"),
    ("GM", 1, "1: the current has a Gauss-Markov part (draws 13-15 drive it)"),
    ("FAULTY", 1, "1: pressure sensors drop or corrupt readings (uniform draws)"),
    ("COMPENSATE", 1, "1: pressure readings referred to the CG with the measured attitude"),
    ("POSITIONS", 12, "pressure sensor positions (m), row-major 4 x 3"),
    ("ACTIVE", 4, "indices of the thrusters the action commands (n_act used)"),
    ("SPREAD_Z", 1, "start pose spread: depth (m)"),
    ("SPREAD_ANG", 1, "start pose spread: roll and pitch (rad)"),
    ("GM_STD", 1, "Gauss-Markov current: standard deviation (m/s)"),
    ("DECAYS", 0, "3 per substep: exp(-t / t_T) at the start, middle and end of each"),
)


def offsets(table: tuple[tuple[str, int, str], ...]) -> dict[str, int]:
    """The offset of each field of ``table``, laid out in order, and ``"_size"`` the total.

    Raises
    ------
    ValueError
        If a name repeats, or a field of size 0 (variable length) is not the last.
    """
    out: dict[str, int] = {}
    at = 0
    for j, (name, size, _) in enumerate(table):
        if name in out:
            raise ValueError(f"field {name!r} appears twice in the layout table")
        if size == 0 and j != len(table) - 1:
            raise ValueError(f"only the last field may have variable length, not {name!r}")
        out[name] = at
        at += size
    out["_size"] = at
    return out


def _generate() -> dict[str, int]:
    names: dict[str, int] = {}
    for prefix, table, total in (
        ("P_", PLANT, "N_PLANT"),
        ("S_", STATE, "N_SIM"),
        ("O_", OUT, "N_OUT"),
        ("C_", TASK, None),
    ):
        at = offsets(table)
        size = at.pop("_size")
        names.update({prefix + name: offset for name, offset in at.items()})
        if total is not None:
            names[total] = size
    return names


_OFFSETS = _generate()
# the offsets as module constants: numba compiles a module global as a literal, so the
# kernel reads ``s[S_X]`` at the speed of ``s[0]``, and a row added to a table moves every
# offset after it with no hand-kept list of names
globals().update(_OFFSETS)
#: The generated names (``P_M``, ``S_X``, ``C_H``, ``N_PLANT`` ...) and the constants above.
__all__ = [
    *_OFFSETS,
    "BLOCK",
    "N_NORMALS",
    "N_NORMALS_GM",
    "N_UNIFORMS",
    "PLANT",
    "STATE",
    "OUT",
    "TASK",
    "n_cfg",
    "offsets",
    "pack",
    "plant_vector",
    "task_constants",
]
_P, _C = offsets(PLANT), offsets(TASK)


def n_cfg(substeps: int) -> int:
    """Length of ``cfg`` for ``substeps`` RK4 steps per control period."""
    return _C["DECAYS"] + 3 * substeps


def pack(table: tuple[tuple[str, int, str], ...], values: dict, length: int) -> np.ndarray:
    """A float row of ``length`` with each of ``values`` (a name of ``table`` to a number or
    a sequence of at most the field's size) at its field; fields not given stay 0.

    Raises
    ------
    KeyError
        For a name that ``table`` has not.
    ValueError
        For a value longer than its field.
    """
    at = offsets(table)
    sizes = {name: size for name, size, _ in table}
    row = np.zeros(length)
    for name, value in values.items():
        if name not in sizes:
            raise KeyError(f"{name!r} is not a field of the layout table")
        v = np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)
        room = sizes[name] if sizes[name] > 0 else length - at[name]
        if v.size > room:
            raise ValueError(f"field {name!r} holds {room} values, got {v.size}")
        row[at[name] : at[name] + v.size] = v
    return row


# ---------------------------------------------------------------- the packers
def plant_vector(params: VehicleParams) -> np.ndarray:
    """The constants :func:`rov_gym.kernel.derivative` reads, for the plant ``params``:
    a row of ``N_PLANT`` floats laid out as :data:`PLANT`."""
    m = float(params.mass)
    xa, ya, za, ka, ma, na = (-float(v) for v in params.added_mass)
    j = np.asarray(params.inertia, dtype=float) + np.diag([ka, ma, na])
    bu = float(params.buoyancy)
    xbb, ybb, zbb = (x * bu for x in params.center_of_buoyancy)
    values = {
        "M": m,
        "XA": xa,
        "YA": ya,
        "ZA": za,
        "ZY": za - ya,
        "XZ": xa - za,
        "YX": ya - xa,
        "J": j,
        "R": np.linalg.inv(j),
        "IM": (1.0 / (m + xa), 1.0 / (m + ya), 1.0 / (m + za)),
        "DL": params.linear_damping,
        "DQ": params.quadratic_damping,
        "WMB": float(params.weight) - bu,
        "XBB": xbb,
        "YBB": ybb,
        "ZBB": zbb,
        "GL": np.asarray(params.thrust_map) * params.thrust_gain,
        "GAIN": float(params.thrust_gain),
    }
    return pack(PLANT, values, _P["_size"])


def task_constants(config: Any) -> np.ndarray:
    """The task's constants as the vector ``cfg`` laid out as :data:`TASK`
    (``n_cfg(config.substeps)`` floats); ``config`` is a :class:`rov_gym.config.TaskConfig`
    (not imported here: the configuration imports this module)."""
    h = config.control_period / config.substeps
    tc = config.vehicle.thruster_time_constant
    s = config.sensor
    values = {
        "H": h,
        "DECAY_END": math.exp(-config.control_period / tc) if tc > 0.0 else 0.0,
        "LIMIT": float(config.vehicle.thrust_limit),
        "WZ": config.depth_weight,
        "WTH": config.pitch_weight,
        "WT": config.thrust_weight,
        "POOL": config.pool_depth,
        "PENALTY": config.termination_penalty,
        "NONFINITE": config.nonfinite_cost,
        "SD": s.depth_noise_std,
        "BIAS": s.depth_bias,
        "RES": s.depth_resolution,
        "TOP": s.max_depth,
        "DROP": s.dropout_rate,
        "BAD": s.dropout_rate + s.corrupt_rate,
        "SA": s.attitude_noise_std,
        "PB": s.pitch_bias,
        "SR": s.rate_noise_std,
        "SV": s.velocity_noise_std,
        "OBS_Z_LO": config.observation_low[obs.DEPTH],
        "OBS_Z_HI": config.observation_high[obs.DEPTH],
        "OBS_V": config.observation_high[obs.U],
        "OBS_R": config.observation_high[obs.P],
        "SUBSTEPS": config.substeps,
        "NSTEPS": config.n_steps,
        "PREVIEW": config.preview_steps,
        "DELAY": config.delay_steps,
        "NACT": config.n_act,
        "GM": float(config.gauss_markov),
        "FAULTY": float(config.faulty),
        "COMPENSATE": float(s.attitude_compensation),
        "POSITIONS": np.asarray(s.depth_positions),
        "ACTIVE": config.active,
        "SPREAD_Z": config.initial_depth_spread,
        "SPREAD_ANG": np.radians(config.initial_angle_spread),
    }
    if config.current is not None:
        values["VN"], values["VE"], values["VD"] = config.current["velocity"]
        if config.gauss_markov:
            std = config.current["gauss_markov_std"]
            decay = math.exp(-config.control_period / config.current["gauss_markov_time"])
            values["GM_DECAY"] = decay
            values["GM_DRIVE"] = std * math.sqrt(1.0 - decay**2)
            values["GM_STD"] = std
    if tc > 0.0:  # exp(-t / t_T) at each RK4 stage time: start, middle and end of each substep
        values["DECAYS"] = [
            math.exp(-t / tc)
            for i in range(config.substeps)
            for t in (i * h, (i + 0.5) * h, (i + 1) * h)
        ]
    return pack(TASK, values, n_cfg(config.substeps))
