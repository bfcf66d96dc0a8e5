"""PoseiBoT's physical parameters as one frozen dataclass.

Values the paper gives are used exactly (mass, inertia tensor I_G, thruster
positions of Table I, the thrust directions behind the appendix's map L, and
the added mass that reproduces the appendix's M_r). Values the paper leaves
open are documented defaults, each with its reason, in the field docstrings
below and in ``docs/model.md``; every one can be overridden, for example
``gym.make("PoseiBoT-Depth-v0", vehicle={"buoyancy": 840.0})``.

Frames and signs follow SNAME / Fossen: the body frame sits at the centre of
gravity (CG), x_b forward, y_b starboard, z_b down; depth ``z`` grows downward.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np

from rov_gym.added_mass import Spheroid, fit_spheroid, spheroid_added_mass
from rov_gym.errors import (
    ParameterError,
    check_array,
    check_keys,
    check_range,
    params_from_mapping,
)

#: Inertia tensor about the CG (kg m^2), the paper's appendix, as printed.
PAPER_INERTIA = (
    (2.835, -1.81e-3, -2.47e-1),
    (-1.81e-3, 8.122, -3.16e-3),
    (-2.47e-1, -3.16e-3, 6.117),
)
#: Thruster positions relative to the CG (m), Table I, rows T1..T4.
PAPER_THRUSTER_POSITIONS = (
    (-0.0288, -0.3126, 0.0016),
    (0.0197, 0.3339, -0.0061),
    (-0.4673, 0.0373, 0.0579),
    (0.4621, -0.0381, 0.0471),
)
#: Thrust directions in the body frame: T1, T2 push along x_b, T3, T4 along z_b (Fig. 4).
THRUSTER_DIRECTIONS = ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
#: The thrust map printed in the appendix, tau = L T (rows X Y Z K M N).
PAPER_L = (
    (1.0, 1.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 1.0, 1.0),
    (0.0, 0.0, 0.0373, -0.0381),
    (0.0016, -0.0061, 0.4673, -0.4621),
    (0.3126, -0.3339, 0.0, 0.0),
)

RHO_FRESH_WATER = 1000.0  # kg/m^3: the paper's tests are in a pool
GRAVITY = 9.81  # m/s^2

#: The spheroid that reproduces the appendix's M_r in fresh water (a ~ 0.343 m, b ~ 0.244 m).
PAPER_SPHEROID: Spheroid = fit_spheroid(rho=RHO_FRESH_WATER)
_ADDED = spheroid_added_mass(PAPER_SPHEROID)

# Drag of the spheroid with a bluff-body coefficient Cd = 1 (open-frame ROV):
# quadratic term 1/2 rho Cd A on the projected areas; rotational terms by strip
# theory over a constant width 2b (surge) or length 2a (roll).
_CD = 1.0
_A, _B = PAPER_SPHEROID.a, PAPER_SPHEROID.b
_QUAD = (
    0.5 * RHO_FRESH_WATER * _CD * math.pi * _B * _B,  # X_u|u|, frontal area pi b^2
    0.5 * RHO_FRESH_WATER * _CD * math.pi * _A * _B,  # Y_v|v|, side area pi a b
    0.5 * RHO_FRESH_WATER * _CD * math.pi * _A * _B,  # Z_w|w|, plan area pi a b
    0.5 * RHO_FRESH_WATER * _CD * _A * _B**4,  # K_p|p|
    0.5 * RHO_FRESH_WATER * _CD * _B * _A**4,  # M_q|q|
    0.5 * RHO_FRESH_WATER * _CD * _B * _A**4,  # N_r|r|
)
_BG = 0.02  # m, metacentric height (centre of buoyancy above the CG)
_WEIGHT = 85.0 * GRAVITY
_ZETA_ROT = 0.3  # damping ratio of the small roll and pitch oscillations
# The restoring stiffness is B * BG (the buoyancy acts at r_B, the weight at the CG);
# the default damping was sized on W * BG, 0.5 % less, which makes the ratio 0.299.
# The numbers are kept: every figure of the project was computed with them.
_K_ROT = _WEIGHT * _BG
_LIN = (
    0.1 * _QUAD[0],  # linear = quadratic at 0.1 m/s, the task's cruise speed
    0.1 * _QUAD[1],
    0.1 * _QUAD[2],
    2.0 * _ZETA_ROT * math.sqrt(_K_ROT * (PAPER_INERTIA[0][0] - _ADDED[3])),
    2.0 * _ZETA_ROT * math.sqrt(_K_ROT * (PAPER_INERTIA[1][1] - _ADDED[4])),
    # yaw has no restoring moment, so no damping ratio defines N_r: it is taken equal to
    # M_q, as the spheroid's symmetry about x_b makes the pitch and yaw terms equal
    2.0 * _ZETA_ROT * math.sqrt(_K_ROT * (PAPER_INERTIA[1][1] - _ADDED[4])),
)


def _tuple(value: Any, shape: tuple[int, ...], name: str, bound: float = 1e6) -> tuple:
    arr = check_array(name, value, shape, low=-bound, high=bound)
    return tuple(map(tuple, arr.tolist())) if arr.ndim == 2 else tuple(arr.tolist())


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the PoseiBoT plant (SI units throughout).

    Sequences may be given as lists (for example from JSON); they are stored
    as tuples so that the dataclass stays hashable and immutable.

    The water density is not a field: the fields that depend on it (``added_mass``,
    ``buoyancy``, ``quadratic_damping`` and the translational ``linear_damping``, all
    proportional to it) hold their fresh-water values (1000 kg/m^3, the paper's pool);
    for another fluid give those fields (for sea water, 1025 kg/m^3, times 1.025).
    """

    mass: float = 85.0
    """Vehicle mass m (kg). Paper, Sec. IV: "about 85 kg"."""

    inertia: tuple = PAPER_INERTIA
    """Inertia tensor I_G about the CG (kg m^2), 3x3, the appendix's matrix."""

    added_mass: tuple = _ADDED
    """Added-mass derivatives (X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot), kg and
    kg m^2, all <= 0. Default: the prolate spheroid that gives the appendix's M_r
    (m - X_udot = 113.0572, m - Z_wdot = 136.5692), see :mod:`rov_gym.added_mass`."""

    gravity: float = GRAVITY
    """Gravitational acceleration (m/s^2)."""

    buoyancy: float = RHO_FRESH_WATER * GRAVITY * PAPER_SPHEROID.volume
    """Buoyancy B (N). Not given by the paper. Default: the weight of water displaced
    by the same spheroid that reproduces M_r (85.44 kg), i.e. about 4.3 N more than
    the weight: slightly positive, as ROVs are trimmed so that they surface when
    power fails."""

    center_of_buoyancy: tuple = (0.0, 0.0, -_BG)
    """Centre of buoyancy r_B relative to the CG in the body frame (m). Not given by
    the paper. Default 2 cm above the CG (z_b points down): a typical metacentric
    height for a small open-frame ROV, giving a pitch restoring stiffness B*BG (the
    buoyancy acts at r_B, the weight at the CG) of about 17 N m/rad."""

    linear_damping: tuple = _LIN
    """Linear damping (X_u, Y_v, Z_w, K_p, M_q, N_r) as positive magnitudes (N s/m,
    N m s). Not given by the paper (it neglects damping in its prediction model). Default:
    translational terms equal to the quadratic drag at 0.1 m/s, the task's cruise
    speed; K_p and M_q give the small roll and pitch oscillations about the restoring
    moment a damping ratio of 0.3 (sized on W*BG; on the stiffness B*BG it is 0.299);
    N_r equals M_q (yaw has no restoring moment; the spheroid is symmetric about x_b)."""

    quadratic_damping: tuple = _QUAD
    """Quadratic damping (X_u|u|, ..., N_r|r|) as positive magnitudes (N s^2/m^2,
    N m s^2). Default: drag 1/2 rho Cd A of the M_r spheroid with Cd = 1 on its
    projected areas, and strip theory for the rotations."""

    thruster_positions: tuple = PAPER_THRUSTER_POSITIONS
    """Thruster positions r_i relative to the CG (m), 4x3, Table I."""

    thruster_directions: tuple = THRUSTER_DIRECTIONS
    """Unit thrust directions d_i in the body frame, 4x3 (Fig. 4 and the appendix's L)."""

    thrust_limit: float = 100.0
    """Largest thrust magnitude per thruster (N). Not given by the paper. Table V's
    pool RMS values reach 88 N, so the thrusters deliver at least that; 100 N is
    the round figure above it. At most 1e150 N, so that the thrust term of the cost stays
    finite (larger limits only serve to drive the state non-finite in tests)."""

    thruster_time_constant: float = 0.1
    """Time constant of the first-order lag from commanded to produced thrust (s);
    0 disables the lag. Not given by the paper; 0.1 s is the spin-up time of a
    small brushless ROV thruster."""

    thrust_gain: float = 1.0
    """Ratio of produced to commanded thrust (1): 1 for the nominal thrusters; a
    model-mismatch scenario sets it to model worn or fouled propellers."""

    def __post_init__(self) -> None:
        # upper bounds far beyond any underwater vehicle, so that every constant of the
        # model stays finite in double precision
        check_range("thrust_gain", self.thrust_gain, low=0.0, low_inclusive=False, high=10.0)
        check_range("mass", self.mass, low=0.0, low_inclusive=False, high=1e6, unit="kg")
        check_range("gravity", self.gravity, low=0.0, low_inclusive=False, high=100.0, unit="m/s^2")
        check_range("buoyancy", self.buoyancy, low=0.0, high=1e8, unit="N")
        check_range(
            "thrust_limit", self.thrust_limit, low=0.0, low_inclusive=False, high=1e150, unit="N"
        )
        check_range(
            "thruster_time_constant", self.thruster_time_constant, low=0.0, high=100.0, unit="s"
        )
        for name, shape, bound in (
            ("inertia", (3, 3), 1e6),
            ("added_mass", (6,), 1e6),
            ("center_of_buoyancy", (3,), 100.0),
            ("linear_damping", (6,), 1e8),
            ("quadratic_damping", (6,), 1e8),
            ("thruster_positions", (4, 3), 100.0),
            ("thruster_directions", (4, 3), 1.0),
        ):
            object.__setattr__(self, name, _tuple(getattr(self, name), shape, name, bound))
        inertia = np.asarray(self.inertia)
        if not np.allclose(inertia, inertia.T) or np.linalg.eigvalsh(inertia).min() <= 0.0:
            raise ParameterError(f"inertia must be symmetric positive definite, got {self.inertia}")
        if max(self.added_mass) > 0.0:
            raise ParameterError(
                f"added_mass derivatives must all be <= 0 (SNAME sign), got {self.added_mass}"
            )
        for name in ("linear_damping", "quadratic_damping"):
            if min(getattr(self, name)) < 0.0:
                raise ParameterError(
                    f"{name} must hold non-negative magnitudes, got {getattr(self, name)}"
                )
        norms = np.linalg.norm(np.asarray(self.thruster_directions), axis=1)
        if not np.allclose(norms, 1.0):
            raise ParameterError(f"thruster_directions must be unit vectors, norms {norms}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | VehicleParams | None) -> VehicleParams:
        """Build from a mapping of field overrides (unknown keys are an error)."""
        return params_from_mapping(cls, values, "vehicle")

    def replace(self, **changes: Any) -> VehicleParams:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    @property
    def weight(self) -> float:
        """Weight W = m g (N)."""
        return self.mass * self.gravity

    @cached_property
    def thrust_map(self) -> np.ndarray:
        """The 6x4 map L with tau = L T: column i is [d_i; r_i x d_i] (appendix)."""
        r = np.asarray(self.thruster_positions)
        d = np.asarray(self.thruster_directions)
        return np.vstack([d.T, np.cross(r, d).T])

    @cached_property
    def rigid_body_mass(self) -> np.ndarray:
        """M_RB (6x6) with the body origin at the CG: diag(m I_3, I_G)."""
        m = np.zeros((6, 6))
        m[:3, :3] = self.mass * np.eye(3)
        m[3:, 3:] = np.asarray(self.inertia)
        return m

    @cached_property
    def added_mass_matrix(self) -> np.ndarray:
        """M_A = -diag(X_udot, ..., N_rdot) (6x6), positive semi-definite."""
        return -np.diag(self.added_mass)

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A (eq. 4)."""
        return self.rigid_body_mass + self.added_mass_matrix

    @cached_property
    def mass_matrix_inverse(self) -> np.ndarray:
        """M^-1."""
        return np.linalg.inv(self.mass_matrix)


#: Plant parameters that a model-mismatch factor scales, and the fields each one scales.
MISMATCH_FIELDS = {
    "added_mass": ("added_mass",),
    "damping": ("linear_damping", "quadratic_damping"),
    "buoyancy": ("buoyancy",),
    "center_of_buoyancy": ("center_of_buoyancy",),
    "thrust_gain": ("thrust_gain",),
}


def check_factors(
    option: str,
    factors: Mapping[str, Any],
    low: float,
    high: float,
    low_inclusive: bool,
    high_inclusive: bool,
) -> dict:
    """Validate a mapping of MISMATCH_FIELDS keys to numbers within bounds; name bad entries."""
    check_keys(option, factors, sorted(MISMATCH_FIELDS), error=ParameterError)
    return {
        k: check_range(
            f"{option}.{k}",
            v,
            low=low,
            high=high,
            low_inclusive=low_inclusive,
            high_inclusive=high_inclusive,
        )
        for k, v in factors.items()
    }


def perturb(params: VehicleParams, factors: Mapping[str, float]) -> VehicleParams:
    """The plant with the fields of each :data:`MISMATCH_FIELDS` key scaled by its factor.

    A factor of exactly 1 leaves the parameters bit-identical.
    """
    changes: dict[str, Any] = {}
    for key, factor in factors.items():
        for name in MISMATCH_FIELDS[key]:
            value = changes.get(name, getattr(params, name))
            if isinstance(value, tuple):
                changes[name] = tuple(v * factor for v in value)
            else:
                changes[name] = value * factor
    return replace(params, **changes) if changes else params


def check_randomized_extremes(
    vehicle: VehicleParams, mismatch: Mapping[str, float], randomize: Mapping[str, float]
) -> None:
    """Raise :class:`ParameterError` unless every plant ``randomize`` can draw is valid.

    A drawn factor of key ``k`` is ``mismatch[k] * (1 + randomize[k] * d)`` with ``d``
    uniform in ``[-1, 1]``; each field a key scales is checked on its own and monotonically
    in its factor, so the plants at ``d = -1`` and ``d = +1`` of each key (the others at
    their mismatch) are the worst cases. Checked when the task is built, not found by a draw.
    """
    for key in sorted(randomize):
        spread = randomize[key]
        if spread == 0.0:
            continue
        base = mismatch.get(key, 1.0)
        for end, d in (("low", -1.0), ("high", 1.0)):
            factor = base * (1.0 + spread * d)
            try:
                perturb(vehicle, {**mismatch, key: factor})
            except ParameterError as e:
                raise ParameterError(
                    f"randomize.{key} = {spread} (times mismatch {base}) lets the plant's factor "
                    f"reach {factor:.6g} at the {end} end of its range [{base * (1 - spread):.6g}, "
                    f"{base * (1 + spread):.6g}], where {e}; narrow randomize.{key} or change "
                    "the vehicle"
                ) from None


#: The nominal plant.
DEFAULT_VEHICLE = VehicleParams()
