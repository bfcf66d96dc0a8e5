"""MPC with a state estimator, and offset-free MPC (disturbance model + target calculator).

Two agents built on :class:`~rov_gym.baselines.mpc.MPCAgent` (same QP, same solver path,
same fallbacks):

``mpc-kf``
    The MPC acting on the estimate of :class:`~rov_gym.baselines.estimator.HeavePitchEstimator`
    (Kalman filter on the MPC's own model, heave and pitch, with the thruster-lag states)
    instead of the raw measurements. The PI pitch loop and the PD fallback act on the
    filtered observation too.

``mpc-offset-free``
    The same, with the prediction model augmented by a constant **input disturbance**
    ``d`` (a heave force, and a pitch moment for ``model="depth-pitch"``) that the filter
    estimates, and a **target calculator** that shifts the input reference by the steady
    input cancelling it:

    .. math::

        x_{k+1} = A x_k + B u_k + B_d d_k, \\quad d_{k+1} = d_k, \\quad y_k = C x_k,

        \\begin{bmatrix} I - A & -B \\\\ H C & 0 \\end{bmatrix}
        \\begin{bmatrix} x_s \\\\ u_s \\end{bmatrix}
        = \\begin{bmatrix} B_d \\hat d \\\\ r \\end{bmatrix}

    (Muske and Badgwell, J. Process Control 12, 2002; Pannocchia and Rawlings, AIChE J. 49,
    2003; Rawlings, Mayne and Diehl, *Model Predictive Control*, 2nd ed., sec. 1.5.2;
    Maeder, Borrelli and Morari, Automatica 45, 2009). ``H C`` selects the tracked outputs
    (depth, and pitch with ``model="depth-pitch"``). When ``u_s`` leaves the thrust box the
    target is the constrained least-squares steady state
    ``min w ||(I - A) x_s - B u_s - B_d d||^2 + ||H C x_s - r||^2 + eps ||u_s||^2`` within
    the box, ``w`` heavy (a small QP, solved through qpsolvers with the MPC's solver; when
    the thrust cannot balance the disturbance no steady state exists, and this is the
    nearest one). The MPC's cost then tracks the reference with ``r_u + u_s`` as its input reference (eq. 8) and predicts with
    ``d`` held: with a constant disturbance and a constant reference, the closed loop's
    steady state has zero depth error whatever ``d`` is (Pannocchia and Rawlings 2003,
    Thm. 1; tested on the linear plant).

Why an input disturbance, not an output one. (1) It is what the plant's mismatch is:
extra buoyancy is a constant heave force, a weaker thruster or a damping error a force
that changes slowly with the manoeuvre; a sensor bias, the one output disturbance of the
task, cannot be told from true depth by any estimator (nothing else measures depth).
(2) The output disturbance model is not detectable here: depth is an integrator of the
heave velocity, so a constant offset on the depth output and the depth state enter the
measurements identically (the detectability condition
``rank [[I - A, -B_d], [C, C_d]] = n + n_d`` of Pannocchia and Rawlings 2003, Lemma 1,
fails; Rawlings, Mayne and Diehl sec. 1.5.2 make the same remark for integrating
plants), while the input disturbance model passes it (tested).

``model`` may also be the path of an ``identified.json`` written by ``rov-sysid`` (or its
folder): the MPC and the filter then use the identified plant
(:func:`rov_gym.baselines.sysid.vehicle_from_identified`), with its damping, in
produced-thrust units (the identified thrust gain scales the thrust limit, so that
commands stay in the thrusters' units). ``make_agent("mpc-sysid:DIR", env)`` is
``mpc-kf`` built that way. ``rov-sysid`` fits its model to the logged true states (an
oracle's data, which no controller on the vehicle has), so ``mpc-sysid`` is labelled as
identified from the true state wherever its figures appear.
"""

from __future__ import annotations

import inspect
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers

from rov_gym.baselines.estimator import (
    NOMINAL_SENSOR,
    HeavePitchEstimator,
    LinearModel,
    delay_steps_of,
    linear_model,
    sensor_of,
)
from rov_gym.baselines.mpc import CondensedMPC, MPCAgent, PredictionModel
from rov_gym.baselines.tuned import tuned_defaults

#: MPCAgent's defaults (so that this module restates none of them).
_MPC_DEFAULTS = {
    k: p.default
    for k, p in inspect.signature(MPCAgent.__init__).parameters.items()
    if p.default is not inspect.Parameter.empty
}
#: Which MPCAgent weight goes with each predicted output.
_OUTPUT_WEIGHT_ARGS = {
    "z": "depth_weight",
    "w": "rate_weight_output",
    "theta": "pitch_weight",
    "q": "pitch_rate_weight",
}
#: The filter's kind: without a disturbance model the EKF (its model has the drag the MPC's
#: lacks); with the disturbance model the filter must run on the MPC's own model (the
#: disturbance is what that model misses), so the KF. The force and moment noises are the
#: tuning protocol's (``baselines/data/tuned.json``, :mod:`rov_gym.baselines.tune`).
DEFAULT_ESTIMATOR = {False: "ekf", True: "kf"}
DEFAULT_DISTURBANCE_NOISE = (0.3, 0.05)
#: Where the filter's measurement noise comes from: the instruments' nominal specification,
#: or (an oracle) the scenario's own sensor model with its true noise and fault rates.
SENSOR_MODELS = ("nominal", "scenario")


class TargetCalculator:
    """Steady-state target ``(x_s, u_s)`` cancelling the disturbance estimate (module docstring).

    Parameters
    ----------
    a, b, bd:
        Discrete model ``x+ = A x + B u + B_d d`` (the MPC's, without disturbance states).
    tracked:
        Rows of ``H C``: the outputs whose set-points are given.
    lower, upper:
        Box on ``u_s`` (the MPC's input limits).
    solver:
        qpsolvers solver for the constrained case.
    epsilon:
        Weight of ``||u_s||^2`` in the constrained case (makes its QP strictly convex).
    """

    def __init__(
        self,
        a: np.ndarray,
        b: np.ndarray,
        bd: np.ndarray,
        tracked: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        solver: str = "clarabel",
        epsilon: float = 1e-6,
    ) -> None:
        n, nu = b.shape
        ny = tracked.shape[0]
        if ny != nu:
            raise ValueError(f"the target calculator needs as many tracked outputs as inputs, "
                             f"got {ny} and {nu}")  # fmt: skip
        self.n, self.nu = n, nu
        self.bd = np.asarray(bd, float)
        self.eq = np.hstack([np.eye(n) - a, -b])  # (I - A) x_s - B u_s = B_d d
        self.m = np.vstack([self.eq, np.hstack([tracked, np.zeros((ny, nu))])])
        if np.linalg.matrix_rank(self.m) < n + nu:
            raise ValueError(
                "the steady-state target problem [[I - A, -B], [H C, 0]] is singular: the "
                "tracked outputs cannot be set independently at steady state"
            )
        self.m_inv = np.linalg.inv(self.m)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.solver, self.epsilon = solver, float(epsilon)
        # constrained case: the steady-state equation as a heavy least-squares term (no steady
        # state may exist when the disturbance exceeds the thrust: then the nearest one)
        self._w_ss = 1e6
        hess = self._w_ss * self.eq.T @ self.eq
        hess[:n, :n] += tracked.T @ tracked
        hess[n:, n:] += self.epsilon * np.eye(nu)
        self._hess, self._tracked = 0.5 * (hess + hess.T), tracked
        self._g = np.vstack([np.hstack([np.zeros((nu, n)), np.eye(nu)]),
                             np.hstack([np.zeros((nu, n)), -np.eye(nu)])])  # fmt: skip
        self._h = np.concatenate([self.upper, -self.lower])
        self.qp_solves = 0
        self.qp_failures = 0

    def __call__(self, d: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
        """``(x_s, u_s, status)`` for disturbance ``d`` and set-points ``r``.

        ``status`` is ``"unconstrained"`` (the exact steady state, ``H C x_s = r``),
        ``"constrained"`` (the box binds: the least-squares steady state within it,
        ``min w ||(I - A) x_s - B u_s - B_d d||^2 + ||H C x_s - r||^2 + eps ||u_s||^2``
        with a heavy ``w``; when the thrust cannot balance ``d`` no steady state exists and
        this is the nearest one) or ``"failed"`` (that QP failed: ``u_s`` clipped to the box).
        """
        rhs = np.concatenate([self.bd @ d, r])
        sol = self.m_inv @ rhs
        x_s, u_s = sol[: self.n], sol[self.n :]
        if np.all(u_s >= self.lower - 1e-9) and np.all(u_s <= self.upper + 1e-9):
            return x_s, u_s, "unconstrained"
        self.qp_solves += 1
        q = -self._w_ss * self.eq.T @ (self.bd @ d)
        q[: self.n] -= self._tracked.T @ r
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                x = qpsolvers.solve_qp(self._hess, q, G=self._g, h=self._h, solver=self.solver)
        except Exception:  # a solver failure must not end the episode
            x = None
        if x is None or not np.all(np.isfinite(x)):
            self.qp_failures += 1
            return x_s, np.clip(u_s, self.lower, self.upper), "failed"
        return x[: self.n], x[self.n :], "constrained"


class ModelEnv:
    """An env as an agent reads it, with another vehicle as its model (an identified plant).

    Only the configuration is read through it (:class:`~rov_gym.baselines.base.EnvConfig`);
    it is never stepped.
    """

    def __init__(self, env: Any, vehicle: Any) -> None:
        self._env = getattr(env, "unwrapped", env)
        self.vehicle = vehicle

    @property
    def unwrapped(self) -> ModelEnv:
        return self

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._env, name)


def _resolve_model_file(model: Any) -> Path | None:
    """The identified.json ``model`` names (a file or its folder), or None for a model name."""
    if isinstance(model, Path) or (
        isinstance(model, str) and model not in ("heave", "depth-pitch")
    ):
        path = Path(model)
        if path.is_dir():
            path = path / "identified.json"
        if not path.is_file():
            raise ValueError(
                f"model must be 'heave', 'depth-pitch' or the path of an identified.json "
                f"(or its folder) written by rov-sysid; {str(model)!r} is neither"
            )
        return path
    return None


class EstimatingMPCAgent(MPCAgent):
    """The MPC on a Kalman-filter estimate; with ``disturbance=True``, offset-free.

    Parameters
    ----------
    env:
        A PoseiBoT-Depth env (configuration and sensor model read at construction).
    model:
        ``"heave"`` (default), ``"depth-pitch"``, or the path of an ``identified.json``
        (or its folder) from ``rov-sysid``: the heave model of the identified plant.
    damping:
        Keep the model's linear damping; default False for the nominal model (the paper's),
        True for an identified one.
    disturbance:
        Augment the model with the constant input disturbance and use the target
        calculator (offset-free MPC).
    estimator:
        ``"kf"`` (Kalman filter on the MPC's linear model) or ``"ekf"`` (nonlinear damping
        and restoring moment). Default: ``"ekf"`` without the disturbance model, ``"kf"``
        with it (:data:`DEFAULT_ESTIMATOR`).
    force_noise, moment_noise:
        The filter's force (N) and moment (N m) noise; default: the tuning protocol's
        (``mpc-kf``'s, or ``mpc-offset-free``'s with the disturbance model).
    disturbance_noise, depth_gate:
        The filter's tuning (:class:`~rov_gym.baselines.estimator.HeavePitchEstimator`).
    calibrated:
        Remove the scenario's configured depth and pitch biases (a known calibration: an
        oracle's knowledge, off by default).
    sensor_model:
        ``"nominal"`` (default): the filter's measurement noise from the instruments'
        nominal specification (:data:`~rov_gym.baselines.estimator.NOMINAL_SENSOR`);
        ``"scenario"``: from the scenario's true sensor model, noise and fault rates (an
        oracle, for comparison only).
    **kwargs:
        Everything :class:`~rov_gym.baselines.mpc.MPCAgent` takes.
    """

    name = "mpc-kf"

    def __init__(
        self,
        env: Any,
        model: str | Path = "heave",
        damping: bool | None = None,
        disturbance: bool = False,
        estimator: str | None = None,
        force_noise: float | None = None,
        moment_noise: float | None = None,
        disturbance_noise: tuple[float, float] = DEFAULT_DISTURBANCE_NOISE,
        depth_gate: float = 4.0,
        calibrated: bool = False,
        sensor_model: str = "nominal",
        **kwargs: Any,
    ) -> None:
        if sensor_model not in SENSOR_MODELS:
            raise ValueError(f"sensor_model must be one of {SENSOR_MODELS}, got {sensor_model!r}")
        self.sensor_model = sensor_model
        model_file = _resolve_model_file(model)
        model_env = env
        if model_file is not None:
            from rov_gym.baselines.identified import vehicle_from_identified

            model_env = ModelEnv(env, vehicle_from_identified(model_file))
            model = "heave"
            damping = True if damping is None else damping
        damping = bool(damping) if damping is not None else False
        self.model_file = model_file
        self.disturbance = bool(disturbance)
        self._s0: np.ndarray | None = None
        super().__init__(model_env, model=model, damping=damping, **kwargs)
        cfg = self.config
        tuned = tuned_defaults("mpc-offset-free" if self.disturbance else "mpc-kf")
        force_noise = tuned["force_noise"] if force_noise is None else force_noise
        moment_noise = tuned["moment_noise"] if moment_noise is None else moment_noise
        self.estimator = HeavePitchEstimator(
            cfg,
            NOMINAL_SENSOR if sensor_model == "nominal" else sensor_of(env),
            kind=DEFAULT_ESTIMATOR[self.disturbance] if estimator is None else estimator,
            damping=damping,
            disturbance=self.disturbance,
            delay_steps=delay_steps_of(env, cfg.control_period),
            force_noise=float(force_noise),
            moment_noise=float(moment_noise),
            disturbance_noise=tuple(disturbance_noise),
            depth_gate=depth_gate,
        )
        if calibrated:  # the scenario's configured biases, removed from the measurements
            sensor = sensor_of(env)
            self.estimator.offsets[0], self.estimator.offsets[1] = (
                sensor.depth_bias, sensor.pitch_bias)  # fmt: skip
        lag = kwargs.get("thruster_lag", _MPC_DEFAULTS["thruster_lag"])
        mpc_lm = linear_model(cfg.vehicle, cfg.control_period, model, damping=damping, lag=lag,
                              disturbance=self.disturbance,
                              w0=self.linearization_speed)  # fmt: skip
        n = self.model.a.shape[0]
        if not (np.allclose(mpc_lm.a[:n, :n], self.model.a) and
                np.allclose(mpc_lm.b[:n], self.model.b)):  # fmt: skip
            raise AssertionError("estimator.linear_model and mpc.build_model disagree")
        self._to_mpc = self._state_map(mpc_lm)
        self.target: TargetCalculator | None = None
        if self.disturbance:
            self._augment(mpc_lm, kwargs)
        self.reset()

    # ----------------------------------------------------------------- set-up
    def _state_map(self, mpc_lm: LinearModel) -> np.ndarray:
        """Matrix from the estimator's state to the MPC model's state (and disturbance)."""
        est = self.estimator.model
        names = mpc_lm.names
        out = np.zeros((len(names), est.n))
        lmap = self.config.vehicle.thrust_map
        for i, name in enumerate(names):
            if name == "Z":  # the heave model's lag state: the produced heave force
                out[i, est.names.index("T3")] = lmap[2, 2]
                out[i, est.names.index("T4")] = lmap[2, 3]
            else:
                out[i, est.names.index(name)] = 1.0
        return out

    def _augment(self, mpc_lm: LinearModel, kwargs: dict) -> None:
        """Rebuild the condensed QP on the disturbance-augmented model; add the target."""
        base, old = self.model, self.qp
        nd = mpc_lm.disturbance.stop - mpc_lm.disturbance.start
        n = base.a.shape[0]
        nu = old.nu
        aug = PredictionModel(
            mpc_lm.a,
            mpc_lm.b,
            np.hstack([base.outputs, np.zeros((base.outputs.shape[0], nd))]),
            base.output_names,
            base.allocation,
            base.lag_states,
            base.depth_row,
            base.rate_row,
            base.heave_mass,
        )

        def arg(name: str) -> Any:
            if name in self.weights:
                return self.weights[name]
            return kwargs.get(name, _MPC_DEFAULTS[name])

        weights = np.array([float(arg(_OUTPUT_WEIGHT_ARGS[k])) for k in base.output_names])
        qp = CondensedMPC(
            aug, old.np, old.nc, weights, arg("input_weight"), arg("move_weight"),
            old.lb[:nu], old.ub[:nu], arg("rate_limit"), arg("output_bounds"),
        )  # fmt: skip
        # the target's steady input u_s joins the state vector s0 = [s; d; u_s]: the input
        # reference of eq. (8) becomes R_u + [u_s; ...; u_s], i.e. q gains -H_r E u_s
        spread = np.tile(np.eye(nu), (qp.nc, 1))
        qp.h_s = np.hstack([qp.h_s, -qp.h_r @ spread])
        if qp.g is not None:
            qp.h_state = np.hstack([qp.h_state, np.zeros((qp.h_state.shape[0], nu))])
        self.model, self.qp = aug, qp
        self._prepare_solver_data()
        self._reference_maps()
        tracked_names = ("z",) if self.model_name == "heave" else ("z", "theta")
        tracked = np.zeros((len(tracked_names), n))
        for i, name in enumerate(tracked_names):
            tracked[i, mpc_lm.names.index(name)] = 1.0
        self.target = TargetCalculator(
            mpc_lm.a[:n, :n], mpc_lm.b[:n], mpc_lm.a[:n, n:], tracked, old.lb[:nu], old.ub[:nu],
            solver=self.solver,
        )  # fmt: skip
        self._target_setpoint = np.zeros(len(tracked_names))

    def reset(self) -> None:
        """Start of an episode: the MPC's memory and the filter."""
        super().reset()
        if getattr(self, "estimator", None) is not None:
            self.estimator.reset()

    # ------------------------------------------------------------------ steps
    def _state(self, obs: np.ndarray) -> np.ndarray:
        """The MPC's state: the filter's estimate (computed in :meth:`thrust`)."""
        return self._s0

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        """Commanded thrusts T1..T4 (N) before clipping, for one validated observation."""
        x = self.estimator.step(obs)
        s = self._to_mpc @ x
        target_info: dict[str, Any] = {}
        if self.target is not None:
            nd = s.size - self.model.lag_states.stop
            d = s[-nd:]
            self._target_setpoint[0] = self.config.reference(obs, 0)[0]
            x_s, u_s, status = self.target(d, self._target_setpoint)
            s = np.concatenate([s, u_s])
            target_info = {"target_state": x_s, "target_input": u_s, "target_status": status,
                           "disturbance": d.copy()}  # fmt: skip
        self._s0 = s
        thrust = super().thrust(self.estimator.filtered_observation(obs))
        self.last_info.update(self.estimator.info())
        self.last_info.update(target_info)
        return thrust


class OffsetFreeMPCAgent(EstimatingMPCAgent):
    """Offset-free MPC: :class:`EstimatingMPCAgent` with the input disturbance model.

    Parameters
    ----------
    env:
        A PoseiBoT-Depth env.
    **kwargs:
        Everything :class:`EstimatingMPCAgent` takes (``disturbance`` is always True).
    """

    name = "mpc-offset-free"

    def __init__(self, env: Any, **kwargs: Any) -> None:
        if "disturbance" in kwargs and not kwargs["disturbance"]:
            raise ValueError("mpc-offset-free always has its disturbance model; use mpc-kf "
                             "for the MPC with the filter alone")  # fmt: skip
        kwargs.pop("disturbance", None)
        super().__init__(env, disturbance=True, **kwargs)


def detectability_rank(a: np.ndarray, bd: np.ndarray, c: np.ndarray, cd: np.ndarray) -> int:
    """``rank [[I - A, -B_d], [C, C_d]]``: the augmented model is detectable iff this is
    ``n + n_d`` (Pannocchia and Rawlings 2003, Lemma 1)."""
    n = a.shape[0]
    m = np.block([[np.eye(n) - a, -bd], [c, cd]])
    return int(np.linalg.matrix_rank(m))


__all__ = [
    "EstimatingMPCAgent",
    "ModelEnv",
    "OffsetFreeMPCAgent",
    "TargetCalculator",
    "detectability_rank",
]
