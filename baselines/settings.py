"""The classical agents' settings: frozen, validated objects, one per controller family.

A controller is built from a task configuration (:class:`~rov_gym.baselines.base.EnvConfig`)
plus its settings; ``make_agent(name, env, **overrides)`` maps its keyword overrides onto
the settings' fields (an unknown key is a one-line error listing the allowed ones)::

    from rov_gym.baselines.mpc import MPCAgent
    from rov_gym.baselines.settings import MPCSettings

    agent = MPCAgent(config, MPCSettings(solver="daqp", horizon=30))

Every value is checked when the object is made (:func:`rov_gym.errors.check_range`, a
one-line :class:`~rov_gym.errors.ParameterError`). A field left ``None`` where the tuning
protocol chose a value takes it from ``baselines/data/tuned.json`` (data, not code;
:mod:`rov_gym.baselines.tuned`).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, TypeVar

from rov_gym.baselines.tuned import tuned_defaults
from rov_gym.errors import ParameterError, UnknownParameterError, check_int, check_range

#: PD defaults: the paper-protocol calibration (docs/calibration.md,
#: ``python -m rov_gym.baselines.paper_protocol --calibrate``): K_p for the paper's depth MSE,
#: K_d = 2 sqrt(K_p (m - Z_wdot)) critically damped on the appendix's heave mass.
DEFAULT_KP = 20.9
DEFAULT_KD = 106.85
#: Pitch PI defaults (N m/rad, N m/(rad s)). The restoring moment (stiffness B*BG, the
#: buoyancy times the metacentric height, about 17 N m/rad) already holds pitch; the PI only
#: removes a steady inclination (time constant of the integral about B*BG / K_i = 8 s).
#: Stiffer gains (30, 10) excite the lightly damped pitch mode through the 0.1 s sampling
#: and thruster lag: with 30 % less damping than nominal they made pitch oscillate by
#: several degrees (docs/baselines.md).
DEFAULT_PITCH_KP = 5.0
DEFAULT_PITCH_KI = 2.0
#: PID integral gain (N/(m s)): ``K_p omega_n / 3`` with ``omega_n = sqrt(K_p / 136.57 kg)``.
DEFAULT_KI = round(DEFAULT_KP * math.sqrt(DEFAULT_KP / 136.5692) / 3.0, 2)
#: How the depth PD differentiates.
DERIVATIVES = ("difference", "velocity")
#: The MPC's prediction models (:func:`rov_gym.baselines.condensed.build_model`).
MODELS = ("heave", "depth-pitch")
#: What the input reference r_u of eq. (8) is (MPCSettings' ``input_reference``).
INPUT_REFERENCES = ("feedforward", "trim")
#: How the QP reaches the solver: through qpsolvers, or DAQP's own call (the fastest path).
INTERFACES = ("qpsolvers", "direct")
#: The filter kinds of the estimating MPC.
ESTIMATORS = ("kf", "ekf")
#: Where the filter's measurement noise comes from (the nominal instruments, or an oracle).
SENSOR_MODELS = ("nominal", "scenario")

S = TypeVar("S", bound="AgentSettings")


def own_keywords(cls: type) -> tuple[str, ...]:
    """The keywords an agent class takes besides its settings' fields (for error messages)."""
    names: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None or klass is object:
            continue
        for p in inspect.signature(init).parameters.values():
            if p.kind is p.KEYWORD_ONLY or (
                p.kind is p.POSITIONAL_OR_KEYWORD and p.name not in ("self", "config", "settings")
            ):
                names.add(p.name)
    return tuple(sorted(names))


def _nonneg(name: str, value: Any) -> float:
    return check_range(name, value, low=0.0)


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")


def _set(obj: Any, **values: Any) -> None:
    for k, v in values.items():
        object.__setattr__(obj, k, v)


@dataclass(frozen=True)
class AgentSettings:
    """Base of the settings objects: the overrides-to-settings mapping."""

    @classmethod
    def allowed(cls) -> tuple[str, ...]:
        """The field names, in order (the keyword overrides ``make_agent`` accepts)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def build(
        cls: type[S],
        settings: S | None = None,
        overrides: Mapping[str, Any] | None = None,
        *,
        agent: str = "",
        extra: tuple[str, ...] = (),
    ) -> S:
        """``settings`` (default: the defaults) with ``overrides`` applied, all validated.

        Without ``settings`` this is ``cls(**overrides)``; with it, the fields it already
        holds (defaults it resolved included) stay unless overridden.

        ``extra`` names the keywords the agent itself takes besides the fields (they are
        listed as allowed in the error for an unknown key).
        """
        if settings is not None and not isinstance(settings, cls):
            raise ParameterError(
                f"settings of {agent or cls.__name__} must be a {cls.__name__}, "
                f"got {type(settings).__name__}"
            )
        overrides = dict(overrides or {})
        unknown = sorted(set(overrides) - set(cls.allowed()))
        if unknown:
            raise UnknownParameterError(
                f"unrecognized keywords for agent {agent or cls.__name__!r}: {unknown}; "
                f"allowed: {', '.join(sorted({*cls.allowed(), *extra}))}"
            )
        if settings is None:  # the defaults: a field left None is resolved with the overrides
            return cls(**overrides)
        return replace(settings, **overrides) if overrides else settings


@dataclass(frozen=True)
class PDSettings(AgentSettings):
    """The PD depth loop plus the paper's PI pitch loop (``pd``).

    ``kp``, ``kd`` (N/m, N s/m): depth gains, the paper-protocol calibration by default;
    ``derivative``: ``"difference"`` (of the measured error) or ``"velocity"``;
    ``pitch_kp``, ``pitch_ki``: pitch PI gains (0 and 0 switch it off); ``pitch_limit``:
    the largest thrust (N) the pitch loop adds to a thruster.
    """

    kp: float = DEFAULT_KP
    kd: float = DEFAULT_KD
    derivative: str = "difference"
    pitch_kp: float = DEFAULT_PITCH_KP
    pitch_ki: float = DEFAULT_PITCH_KI
    pitch_limit: float = 5.0

    def __post_init__(self) -> None:
        _choice("derivative", self.derivative, DERIVATIVES)
        _set(self, kp=_nonneg("kp", self.kp), kd=_nonneg("kd", self.kd))
        for name in ("pitch_kp", "pitch_ki", "pitch_limit"):
            check_range(name, getattr(self, name))


@dataclass(frozen=True)
class PIDSettings(PDSettings):
    """:class:`PDSettings` plus the depth integral gain ``ki`` (N/(m s)) (``pid``)."""

    ki: float = DEFAULT_KI

    def __post_init__(self) -> None:
        super().__post_init__()
        _set(self, ki=_nonneg("ki", self.ki))


@dataclass(frozen=True)
class PIDFFSettings(AgentSettings):
    """PID with the reference's feedforward and a pitch PID (``pid-ff``).

    A gain left None is the tuning protocol's (``baselines/data/tuned.json``, entry ``agent``
    of :meth:`resolved`).
    """

    kp: float | None = None
    kd: float | None = None
    ki: float | None = None
    lead: float | None = None
    feedforward: bool = True
    pitch_kp: float | None = None
    pitch_kd: float | None = None
    pitch_ki: float | None = None
    pitch_limit: float = 5.0

    #: The fields a None of which is the tuning protocol's value.
    _tuned = ("kp", "kd", "ki", "lead", "pitch_kp", "pitch_kd", "pitch_ki")

    def resolved(self, agent: str) -> PIDFFSettings:
        """The settings with every None gain taken from ``agent``'s tuned entry, checked."""
        tuned = tuned_defaults(agent)
        gains = {}
        for name in self._tuned:
            value = getattr(self, name)
            gains[name] = _nonneg(name, tuned[name] if value is None else value)
        return replace(self, **gains)


@dataclass(frozen=True)
class PIDFFKFSettings(PIDFFSettings):
    """:class:`PIDFFSettings` plus the Kalman filter's tuning (``pid-ff-kf``).

    ``force_noise`` (N) and ``moment_noise`` (N m), None: the tuning protocol's;
    ``depth_gate``: the depth innovation's gate (standard deviations, > 0).
    """

    _tuned = (*PIDFFSettings._tuned, "force_noise", "moment_noise")

    force_noise: float | None = None
    moment_noise: float | None = None
    depth_gate: float = 4.0

    def __post_init__(self) -> None:
        if not (self.depth_gate > 0.0):
            raise ParameterError(
                f"depth_gate must be > 0 (inf for no gate), got {self.depth_gate!r}"
            )


@dataclass(frozen=True)
class MPCSettings(AgentSettings):
    """The constrained MPC of eqs. (6)-(10) (``mpc``; the other MPCs start from it).

    Fields, as :class:`~rov_gym.baselines.mpc.MPCAgent` documents them: ``solver``,
    ``horizon`` (N_P) and ``control_horizon`` (N_C), the weights ``depth_weight`` and
    ``move_weight`` (None: the tuning protocol's), ``rate_weight_output``, ``pitch_weight``,
    ``pitch_rate_weight`` and ``input_weight``, the ``model``, ``damping``,
    ``linearization_speed`` (None: the dive's cruise speed), ``thruster_lag``,
    ``rate_limit``, ``output_bounds``, ``thrust_margin``, ``pd_gains`` and
    ``pd_derivative``, the pitch PI's ``pitch_kp``, ``pitch_ki`` and ``pitch_limit``,
    ``solver_options``, ``interface`` and ``input_reference``.
    """

    solver: str = "clarabel"
    horizon: int = 20
    control_horizon: int = 5
    depth_weight: float | None = None
    rate_weight_output: float = 0.0
    pitch_weight: float = 1.0e3
    pitch_rate_weight: float = 0.0
    input_weight: float = 1.0e-3
    move_weight: float | None = None
    model: str = "heave"
    damping: bool = False
    linearization_speed: float | None = None
    thruster_lag: bool = True
    rate_limit: float | None = None
    output_bounds: dict[str, tuple[float, float]] | None = None
    thrust_margin: float = 5.0
    pd_gains: tuple[float, float] | None = None
    pd_derivative: str = "difference"
    pitch_kp: float = DEFAULT_PITCH_KP
    pitch_ki: float = DEFAULT_PITCH_KI
    pitch_limit: float = 5.0
    solver_options: dict[str, Any] | None = field(default=None, compare=False)
    interface: str = "qpsolvers"
    input_reference: str = "feedforward"

    def __post_init__(self) -> None:
        import qpsolvers

        _choice("interface", self.interface, INTERFACES)
        if self.interface == "direct" and self.solver != "daqp":
            raise ParameterError(
                f"interface='direct' exists for solver 'daqp' only, got {self.solver!r}"
            )
        _choice("input_reference", self.input_reference, INPUT_REFERENCES)
        if self.solver not in qpsolvers.available_solvers:
            raise ParameterError(
                f"solver {self.solver!r} is not installed for qpsolvers; available: "
                f"{sorted(qpsolvers.available_solvers)}"
            )
        self._check_model()
        _choice("pd_derivative", self.pd_derivative, DERIVATIVES)
        horizon = check_int("horizon (N_P)", self.horizon, low=1, high=10_000)
        check_int(f"control_horizon (N_C, at most N_P={horizon})", self.control_horizon,
                  low=1, high=horizon)  # fmt: skip
        tuned = tuned_defaults("mpc")
        weights = {
            "depth_weight": tuned["depth_weight"]
            if self.depth_weight is None
            else self.depth_weight
        }
        for name in ("rate_weight_output", "pitch_weight", "pitch_rate_weight", "input_weight"):
            weights[name] = getattr(self, name)
        weights = {k: _nonneg(k, v) for k, v in weights.items()}
        move = tuned["move_weight"] if self.move_weight is None else self.move_weight
        weights["move_weight"] = check_range("move_weight (R)", move, low=0.0, low_inclusive=False)
        _set(self, **weights, thrust_margin=_nonneg("thrust_margin", self.thrust_margin))
        if self.linearization_speed is not None:
            _nonneg("linearization_speed", self.linearization_speed)
        if self.rate_limit is not None:
            check_range("rate_limit", self.rate_limit, low=0.0, low_inclusive=False, unit="N")
        if self.pd_gains is not None:
            if len(self.pd_gains) != 2:
                raise ParameterError(f"pd_gains must be (kp, kd), got {self.pd_gains!r}")
            _set(self, pd_gains=tuple(self.pd_gains))
        for name in ("pitch_kp", "pitch_ki", "pitch_limit"):
            check_range(name, getattr(self, name))
        if not isinstance(self.thruster_lag, bool):
            raise ParameterError(f"thruster_lag must be True or False, got {self.thruster_lag!r}")

    def _check_model(self) -> None:
        _choice("model", self.model, MODELS)
        if not isinstance(self.damping, bool):
            raise ParameterError(f"damping must be True or False, got {self.damping!r}")

    @property
    def weights(self) -> dict[str, float]:
        """The cost weights in use (eqs. 7-9)."""
        names = ("depth_weight", "rate_weight_output", "pitch_weight", "pitch_rate_weight",
                 "input_weight", "move_weight")  # fmt: skip
        return {k: getattr(self, k) for k in names}


@dataclass(frozen=True)
class EstimatingMPCSettings(MPCSettings):
    """:class:`MPCSettings` plus the filter's (``mpc-kf``, ``mpc-offset-free``, ``mpc-sysid``).

    ``model`` may also be the path of an ``identified.json`` (or its folder); ``damping``
    None is False for a nominal model and True for an identified one; ``estimator`` None is
    ``"ekf"`` without the disturbance model and ``"kf"`` with it; ``force_noise`` and
    ``moment_noise`` None are the tuning protocol's. See
    :class:`~rov_gym.baselines.offset_free.EstimatingMPCAgent`.
    """

    model: Any = "heave"
    damping: bool | None = None
    disturbance: bool = False
    estimator: str | None = None
    force_noise: float | None = None
    moment_noise: float | None = None
    disturbance_noise: tuple[float, float] = (0.3, 0.05)
    depth_gate: float = 4.0
    calibrated: bool = False
    sensor_model: str = "nominal"

    def _check_model(self) -> None:
        # a model name or the path of an identified.json (resolved by the agent); damping None
        # is resolved with it
        if not (isinstance(self.model, str) or hasattr(self.model, "__fspath__")):
            raise ParameterError(
                f"model must be one of {MODELS} or the path of an identified.json, got {self.model!r}"
            )
        if self.damping is not None and not isinstance(self.damping, bool):
            raise ParameterError(f"damping must be True, False or None, got {self.damping!r}")

    def __post_init__(self) -> None:
        super().__post_init__()
        _choice("sensor_model", self.sensor_model, SENSOR_MODELS)
        if self.estimator is not None:
            _choice("estimator", self.estimator, ESTIMATORS)
        for name in ("force_noise", "moment_noise"):
            if getattr(self, name) is not None:
                _nonneg(name, getattr(self, name))
        if not (self.depth_gate > 0.0):
            raise ParameterError(
                f"depth_gate must be > 0 (inf for no gate), got {self.depth_gate!r}"
            )
        if len(self.disturbance_noise) != 2 or not all(
            math.isfinite(v) and v >= 0.0 for v in self.disturbance_noise
        ):
            raise ParameterError(
                f"disturbance_noise must be two finite numbers >= 0, got {self.disturbance_noise!r}"
            )
