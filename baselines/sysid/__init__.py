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
Modules
-------
:mod:`.logs` the episode-log format (reading, checking, finding logs); :mod:`.excitation`
the excited PD and the logging of its episodes (through :func:`rov_gym.rollout.run_episode`);
:mod:`.regression` the regressors and their least squares; :mod:`.fit` the identification
and the mismatch factors; :mod:`.plant` the heave-pitch plant (simulation, synthetic logs,
validation); :mod:`.report` ``identified.json`` and the summary; :mod:`.cli` ``rov-sysid``.
The ``identified.json`` reader that a controller uses is
:mod:`rov_gym.baselines.identified`.
"""

from __future__ import annotations

from rov_gym.baselines.identified import (
    IDENTIFIED_FORMAT,
    IDENTIFIED_VERSION,
    SysIdError,
    vehicle_from_identified,
)
from rov_gym.baselines.sysid.cli import main, run
from rov_gym.baselines.sysid.excitation import (
    EXCITATION_DIVE,
    EXCITATIONS,
    ExcitedPD,
    log_episodes,
)
from rov_gym.baselines.sysid.fit import CRUISE_SPEED, IDENTIFIABLE_SE, Identified, identify
from rov_gym.baselines.sysid.logs import (
    LOG_ARRAYS,
    LOG_FORMAT,
    LOG_FORMAT_VERSION,
    REQUIRED_ARRAYS,
    Trace,
    find_traces,
    log_meta,
    read_trace,
    write_trace,
)
from rov_gym.baselines.sysid.plant import HeavePitchPlant, simulate, synthetic_log, validate
from rov_gym.baselines.sysid.regression import (
    HEAVE_PARAMS,
    NEEDS,
    PITCH_PARAMS,
    RANK_TOL,
    THRUST_PARAMS,
    Fit,
    Regression,
    fossen_parameters,
    least_squares,
    nominal_parameters,
    regressors,
    thrust_integral,
)
from rov_gym.baselines.sysid.report import identified_document, summary

__all__ = [
    "CRUISE_SPEED",
    "EXCITATIONS",
    "EXCITATION_DIVE",
    "HEAVE_PARAMS",
    "IDENTIFIABLE_SE",
    "IDENTIFIED_FORMAT",
    "IDENTIFIED_VERSION",
    "LOG_ARRAYS",
    "LOG_FORMAT",
    "LOG_FORMAT_VERSION",
    "NEEDS",
    "PITCH_PARAMS",
    "RANK_TOL",
    "REQUIRED_ARRAYS",
    "THRUST_PARAMS",
    "ExcitedPD",
    "Fit",
    "HeavePitchPlant",
    "Identified",
    "Regression",
    "SysIdError",
    "Trace",
    "find_traces",
    "fossen_parameters",
    "identified_document",
    "identify",
    "least_squares",
    "log_episodes",
    "log_meta",
    "main",
    "nominal_parameters",
    "read_trace",
    "regressors",
    "run",
    "simulate",
    "summary",
    "synthetic_log",
    "thrust_integral",
    "validate",
    "vehicle_from_identified",
    "write_trace",
]
