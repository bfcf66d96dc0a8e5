"""Added mass of PoseiBoT from the prolate-spheroid approximation.

The paper approximates PoseiBoT by a prolate ellipsoid (a spheroid: semi-axis
``a`` along x_b, ``b = c`` across) to compute its added mass, and prints only
the result for surge and heave, ``M_r = diag(m - X_udot, m - Z_wdot) =
diag(113.0572, 136.5692)`` (appendix). This module inverts that: it finds the
spheroid that reproduces both figures and returns all six added-mass
derivatives of that same spheroid.

The formulas are Lamb's k-factors for a prolate spheroid as given in Fossen's
*Handbook of Marine Craft Hydrodynamics and Motion Control* (2011, sec. 6.4).
With eccentricity ``e = sqrt(1 - (b/a)^2)``:

.. math::

    \\alpha_0 = \\frac{2(1-e^2)}{e^3}\\left(\\tfrac12\\ln\\frac{1+e}{1-e} - e\\right),\\qquad
    \\beta_0 = \\frac{1}{e^2} - \\frac{1-e^2}{2e^3}\\ln\\frac{1+e}{1-e}

    X_{\\dot u} = -\\frac{\\alpha_0}{2-\\alpha_0} m_f,\\quad
    Y_{\\dot v} = Z_{\\dot w} = -\\frac{\\beta_0}{2-\\beta_0} m_f,\\quad K_{\\dot p} = 0

    N_{\\dot r} = M_{\\dot q} = -\\frac15
      \\frac{(b^2-a^2)^2(\\alpha_0-\\beta_0)}{2(b^2-a^2)+(b^2+a^2)(\\beta_0-\\alpha_0)} m_f

where ``m_f = 4/3 pi rho a b^2`` is the mass of displaced fluid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rov_gym.errors import ParameterError

#: The appendix's ``m - X_udot`` and ``m - Z_wdot`` (kg) and the paper's mass.
PAPER_MASS = 85.0
PAPER_M_R = (113.0572, 136.5692)


@dataclass(frozen=True)
class Spheroid:
    """A prolate spheroid in water: semi-axes ``a`` (along x_b) >= ``b`` (m), density (kg/m^3)."""

    a: float
    b: float
    rho: float

    @property
    def volume(self) -> float:
        """Volume (m^3)."""
        return 4.0 / 3.0 * math.pi * self.a * self.b * self.b

    @property
    def displaced_mass(self) -> float:
        """Mass of the displaced fluid ``m_f`` (kg)."""
        return self.rho * self.volume


def lamb_k_factors(e: float) -> tuple[float, float]:
    """Return Lamb's ``(alpha_0, beta_0)`` for a prolate spheroid of eccentricity ``e``."""
    if not 0.0 < e < 1.0:
        raise ParameterError(f"eccentricity must lie in (0, 1), got {e!r}")
    log_term = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log_term - e)
    beta0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e**3) * log_term
    return alpha0, beta0


def spheroid_added_mass(s: Spheroid) -> tuple[float, float, float, float, float, float]:
    """Added-mass derivatives ``(X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot)`` of ``s``.

    Units kg for the first three, kg m^2 for the last three. All are <= 0 in
    SNAME sign convention: the added-mass matrix is ``M_A = -diag(...)``.
    """
    if not s.a > s.b > 0.0:
        raise ParameterError(f"a prolate spheroid needs a > b > 0, got a={s.a!r}, b={s.b!r}")
    e = math.sqrt(1.0 - (s.b / s.a) ** 2)
    alpha0, beta0 = lamb_k_factors(e)
    mf = s.displaced_mass
    x_udot = -alpha0 / (2.0 - alpha0) * mf
    z_wdot = -beta0 / (2.0 - beta0) * mf
    a2, b2 = s.a * s.a, s.b * s.b
    m_qdot = (
        -0.2
        * (b2 - a2) ** 2
        * (alpha0 - beta0)
        / (2.0 * (b2 - a2) + (b2 + a2) * (beta0 - alpha0))
        * mf
    )
    return (x_udot, z_wdot, z_wdot, 0.0, m_qdot, m_qdot)


def _bisect(f, lo: float, hi: float, tol: float = 1e-15) -> float:
    flo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm < 0.0) == (flo < 0.0):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo < tol:
            break
    return 0.5 * (lo + hi)


def fit_spheroid(
    x_udot: float = PAPER_MASS - PAPER_M_R[0],
    z_wdot: float = PAPER_MASS - PAPER_M_R[1],
    rho: float = 1000.0,
) -> Spheroid:
    """The prolate spheroid in fluid of density ``rho`` whose added mass is ``x_udot``, ``z_wdot``.

    The ratio ``Z_wdot / X_udot`` depends on the eccentricity alone and fixes
    ``b/a``; the magnitude then fixes the displaced mass and so the size. The
    defaults are the paper's: ``X_udot = 85 - 113.0572`` and ``Z_wdot = 85 - 136.5692`` kg.
    """
    if not (x_udot < 0.0 and z_wdot < 0.0):
        raise ParameterError("added-mass derivatives must be negative (SNAME convention)")
    target = z_wdot / x_udot  # > 1 for a prolate spheroid

    def ratio_error(e: float) -> float:
        alpha0, beta0 = lamb_k_factors(e)
        return (beta0 / (2.0 - beta0)) / (alpha0 / (2.0 - alpha0)) - target

    e = _bisect(ratio_error, 1e-4, 1.0 - 1e-9)
    alpha0, _ = lamb_k_factors(e)
    mf = -x_udot / (alpha0 / (2.0 - alpha0))
    b_over_a = math.sqrt(1.0 - e * e)
    a = (mf / rho / (4.0 / 3.0 * math.pi * b_over_a**2)) ** (1.0 / 3.0)
    return Spheroid(a=a, b=a * b_over_a, rho=rho)
