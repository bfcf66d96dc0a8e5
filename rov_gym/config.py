"""The validated configuration of a PoseiBoT-Depth-v0 task: one object for both envs.

:class:`TaskConfig` takes the keyword arguments of :class:`rov_gym.env.PoseiBoTDepthEnv`
(the single env and the batched env take the same ones), checks every one of them
with :mod:`rov_gym.errors` (type, range, unit, and the consistency of the sensor range,
the observation bounds, the pool and the reference), and derives what the step needs:
the episode length, the reference at every control step, the observation bounds, the
simulated plant, and the constant vectors the compiled kernel (:mod:`rov_gym.kernel`)
reads.

The bounds of the numeric parameters keep the memory and the time of an episode
finite: at most :data:`MAX_STEPS` control steps an episode, :data:`MAX_SUBSTEPS` RK4
steps a control period, :data:`MAX_PREVIEW` preview points and :data:`MAX_DELAY_STEPS`
periods of actuation delay.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rov_gym import obs
from rov_gym.errors import ParameterError, check_array, check_int, check_keys, check_range
from rov_gym.kernel_layout import N_NORMALS, N_NORMALS_GM, task_constants
from rov_gym.loop_randomization import check_randomize_loop
from rov_gym.sensors import SensorParams, fused_depth_range, measurable_depth
from rov_gym.trajectory import LSPB
from rov_gym.vehicle import (
    MISMATCH_FIELDS,
    VehicleParams,
    check_factors,
    check_randomized_extremes,
    perturb,
)

#: Action modes: which thrusters (indices into T1..T4) the action commands.
ACTION_MODES = {"vertical": (2, 3), "all": (0, 1, 2, 3)}
#: Keys of the ``current`` option.
CURRENT_KEYS = ("velocity", "gauss_markov_std", "gauss_markov_time")
#: Keys of the ``random_dive`` option: ranges ``[lo, hi]`` of the LSPB drawn at each reset.
RANDOM_DIVE_KEYS = ("start_depth", "end_depth", "start_time", "duration", "blend_fraction")
#: Largest number of control steps in an episode.
MAX_STEPS = 1_000_000
#: Largest number of RK4 steps per control period.
MAX_SUBSTEPS = 1000
#: Largest number of future reference points in the observation.
MAX_PREVIEW = 1000
#: Largest actuation delay, in control periods.
MAX_DELAY_STEPS = 1000
#: Bounds of the observation entries that do not depend on the configuration.
VELOCITY_BOUND = 5.0  # m/s
RATE_BOUND = 10.0  # rad/s
#: The depth observation is at least this wide (m), whatever the sensors' range.
DEPTH_BOUNDS = (-1.0, 6.0)


def episode_steps(episode_duration: float = 60.0, control_period: float = 0.1) -> int:
    """Control steps of an episode: ``round(episode_duration / control_period)`` (at least 1)."""
    return max(1, int(round(episode_duration / control_period)))


def _check_current(current: Any) -> dict | None:
    if current is None:
        return None
    check_keys("current", current, CURRENT_KEYS, error=ParameterError)
    velocity = check_array(
        "current.velocity (earth-frame [V_N, V_E, V_D])",
        current.get("velocity", (0.0, 0.0, 0.0)),
        (3,),
        low=-5.0,
        high=5.0,
        unit="m/s",
    )
    std = check_range(
        "current.gauss_markov_std", current.get("gauss_markov_std", 0.0), low=0.0, high=5.0,
        unit="m/s",
    )  # fmt: skip
    time = check_range(
        "current.gauss_markov_time", current.get("gauss_markov_time", 60.0), low=0.0,
        low_inclusive=False, high=1e6, unit="s",
    )  # fmt: skip
    return {
        "velocity": tuple(velocity.tolist()),
        "gauss_markov_std": std,
        "gauss_markov_time": time,
    }


def _check_random_dive(option: Any, trajectory: LSPB) -> dict | None:
    if option is None:
        return None
    check_keys("random_dive", option, RANDOM_DIVE_KEYS, error=ParameterError)
    fixed = trajectory.dive_parameters()
    limits = {
        "start_depth": (0.0, 1e3, "m"),
        "end_depth": (0.0, 1e3, "m"),
        "start_time": (0.0, 1e6, "s"),
        "duration": (1e-3, 1e6, "s"),
        "blend_fraction": (1e-3, 1.0, ""),
    }
    out = {}
    for key in RANDOM_DIVE_KEYS:
        lo_b, hi_b, unit = limits[key]
        if key in option:
            lo, hi = check_array(f"random_dive.{key}", option[key], (2,), low=lo_b, high=hi_b,
                                 unit=unit)  # fmt: skip
            if lo > hi:
                raise ParameterError(
                    f"random_dive.{key} must be [lo, hi] with lo <= hi, got {option[key]!r}"
                )
        else:
            lo = hi = fixed[key]
        out[key] = (float(lo), float(hi))
    return out


def lspb_from_unit(ranges: Mapping[str, tuple[float, float]], u: Any) -> LSPB:
    """The LSPB with each ``random_dive`` field at ``lo + (hi - lo) * (u + 1) / 2``.

    ``u`` holds one number in ``[-1, 1]`` per key of :data:`RANDOM_DIVE_KEYS`, in order
    (the env draws them uniformly at reset).
    """
    v = {}
    for key, x in zip(RANDOM_DIVE_KEYS, u, strict=True):
        lo, hi = ranges[key]
        v[key] = lo + (hi - lo) * 0.5 * (float(x) + 1.0)
    return LSPB(
        start_depth=v["start_depth"],
        end_depth=v["end_depth"],
        start_time=v["start_time"],
        duration=v["duration"],
        blend_time=v["blend_fraction"] * 0.5 * v["duration"],
    )


def _check_step_count(episode_duration: Any, checked: Mapping[str, Any]) -> None:
    """At most :data:`MAX_STEPS` control steps an episode."""
    episode_duration, control_period = checked["episode_duration"], checked["control_period"]
    steps = episode_duration / control_period
    if steps > MAX_STEPS:
        raise ParameterError(
            f"episode_duration / control_period must give at most {MAX_STEPS} steps, got "
            f"{episode_duration} s / {control_period} s = {steps:.6g} steps"
        )


def _check_delay_steps(actuation_delay: Any, checked: Mapping[str, Any]) -> None:
    """A whole number of control periods, at most :data:`MAX_DELAY_STEPS`."""
    control_period = checked["control_period"]
    delay_steps = checked["actuation_delay"] / control_period
    if abs(delay_steps - round(delay_steps)) > 1e-9 * max(1.0, delay_steps):
        raise ParameterError(
            f"actuation_delay must be a multiple of control_period ({control_period} s), "
            f"got {actuation_delay!r}"
        )
    if round(delay_steps) > MAX_DELAY_STEPS:
        raise ParameterError(
            f"actuation_delay must be at most {MAX_DELAY_STEPS} control periods, got "
            f"{actuation_delay!r} s = {round(delay_steps)} periods"
        )


@dataclass(frozen=True)
class OptionRange:
    """A numeric env option's check: it must lie in ``[low, high]`` (in ``unit``).

    A bound given as a string is the checked value of that option, checked before this
    one; ``then(value, checked)`` checks what the option must agree with once it is
    checked (``value`` as given, ``checked`` every option checked so far, this one
    included).
    """

    name: str
    low: float | str
    high: float | str
    unit: str = ""
    integer: bool = False
    low_inclusive: bool = True
    high_inclusive: bool = True
    then: Callable[[Any, Mapping[str, Any]], None] | None = None

    def check(self, value: Any, checked: Mapping[str, Any]) -> float | int:
        """``value`` as a float (an int if ``integer``), or a one-line ``ParameterError``."""
        low = checked[self.low] if isinstance(self.low, str) else self.low
        high = checked[self.high] if isinstance(self.high, str) else self.high
        if self.integer:
            out: float | int = check_int(self.name, value, low=low, high=high, unit=self.unit)
        else:
            out = check_range(self.name, value, low=low, high=high, unit=self.unit,
                              low_inclusive=self.low_inclusive,
                              high_inclusive=self.high_inclusive)  # fmt: skip
        if self.then is not None:
            self.then(value, {**checked, self.name: out})
        return out


@dataclass(frozen=True)
class OptionChoice:
    """An env option that is one of the names ``choices``."""

    name: str
    choices: Mapping[str, Any]

    def check(self, value: Any, checked: Mapping[str, Any]) -> str:
        """``value``, or a one-line ``ParameterError`` listing the choices."""
        if not isinstance(value, str) or value not in self.choices:
            raise ParameterError(
                f"{self.name} must be one of {sorted(self.choices)}, got {value!r}"
            )
        return value


#: The env's scalar options as data, in the order :meth:`TaskConfig.from_kwargs` checks
#: them (their defaults are its signature's; their meaning, the ``## Arguments`` of
#: :class:`rov_gym.env.PoseiBoTDepthEnv`).
SCALAR_OPTIONS: tuple[OptionRange | OptionChoice, ...] = (
    OptionRange("control_period", 1e-3, 10.0, "s"),
    OptionRange("episode_duration", "control_period", 1e7, "s", then=_check_step_count),
    OptionRange("substeps", 1, MAX_SUBSTEPS, integer=True),
    OptionChoice("action_mode", ACTION_MODES),
    OptionRange("preview_steps", 0, MAX_PREVIEW, integer=True),
    OptionRange("pool_depth", 0.0, 1e3, "m", low_inclusive=False),
    OptionRange("depth_weight", 0.0, 1e6),
    OptionRange("pitch_weight", 0.0, 1e6),
    OptionRange("thrust_weight", 0.0, 1e6),
    OptionRange("initial_depth_spread", 0.0, 1.0, "m"),
    OptionRange("initial_angle_spread", 0.0, 30.0, "deg"),
    OptionRange("actuation_delay", 0.0, "episode_duration", "s", high_inclusive=False,
                then=_check_delay_steps),
)  # fmt: skip


@dataclass(frozen=True)
class TaskConfig:
    """Every argument of PoseiBoT-Depth-v0, validated, and what follows from them.

    Build it with :meth:`from_kwargs`; the fields are documented in
    :class:`rov_gym.env.PoseiBoTDepthEnv`. Arrays are read-only.
    """

    vehicle: VehicleParams
    sensor: SensorParams
    trajectory: LSPB
    episode_duration: float
    control_period: float
    substeps: int
    action_mode: str
    preview_steps: int
    depth_weight: float
    pitch_weight: float
    thrust_weight: float
    initial_depth_spread: float
    initial_angle_spread: float
    pool_depth: float
    current: dict | None
    mismatch: dict
    randomize: dict
    actuation_delay: float
    random_dive: dict | None
    randomize_loop: dict | None = None
    # derived
    n_steps: int = field(init=False)
    delay_steps: int = field(init=False)
    active: tuple = field(init=False)
    n_act: int = field(init=False)
    n_obs: int = field(init=False)
    times: np.ndarray = field(init=False, repr=False)
    reference: np.ndarray = field(init=False, repr=False)
    observation_low: np.ndarray = field(init=False, repr=False)
    observation_high: np.ndarray = field(init=False, repr=False)
    plant: VehicleParams = field(init=False, repr=False)
    termination_penalty: float = field(init=False)
    nonfinite_cost: float = field(init=False)
    n_normals: int = field(init=False)
    faulty: bool = field(init=False)

    @classmethod
    def from_kwargs(
        cls,
        vehicle: VehicleParams | Mapping[str, Any] | None = None,
        sensor: SensorParams | Mapping[str, Any] | None = None,
        trajectory: LSPB | Mapping[str, Any] | None = None,
        episode_duration: float = 60.0,
        control_period: float = 0.1,
        substeps: int = 1,
        action_mode: str = "vertical",
        preview_steps: int = 20,
        depth_weight: float = 100.0,
        pitch_weight: float = 0.04,
        thrust_weight: float = 0.01,
        initial_depth_spread: float = 0.05,
        initial_angle_spread: float = 1.0,
        pool_depth: float = 5.0,
        current: Mapping[str, Any] | None = None,
        mismatch: Mapping[str, float] | None = None,
        randomize: Mapping[str, float] | None = None,
        actuation_delay: float = 0.0,
        random_dive: Mapping[str, Any] | None = None,
        randomize_loop: Mapping[str, Any] | None = None,
    ) -> TaskConfig:
        """Validate the env's keyword arguments (see ``PoseiBoTDepthEnv``) into a config.

        Raises
        ------
        ParameterError
            (a ``ValueError``) naming the argument, the value and the range allowed.
        TypeError
            For an unknown field of ``vehicle``, ``sensor`` or ``trajectory``.
        """
        given = dict(locals())  # the arguments as given, by name
        vehicle = VehicleParams.from_mapping(vehicle)
        sensor = SensorParams.from_mapping(sensor)
        trajectory = LSPB.from_mapping(trajectory)
        checked: dict[str, Any] = {}
        for option in SCALAR_OPTIONS:
            checked[option.name] = option.check(given[option.name], checked)
        loop = (checked["control_period"], checked["actuation_delay"], checked["episode_duration"])
        return cls(
            vehicle=vehicle,
            sensor=sensor,
            trajectory=trajectory,
            **checked,
            current=_check_current(current),
            mismatch=check_factors("mismatch", mismatch or {}, 0.0, 10.0, False, True),
            randomize=check_factors("randomize", randomize or {}, 0.0, 1.0, True, False),
            random_dive=_check_random_dive(random_dive, trajectory),
            randomize_loop=check_randomize_loop(randomize_loop, *loop, MAX_DELAY_STEPS),
        )

    def __post_init__(self) -> None:
        put = object.__setattr__
        n_steps = episode_steps(self.episode_duration, self.control_period)
        put(self, "n_steps", n_steps)
        put(self, "delay_steps", int(round(self.actuation_delay / self.control_period)))
        active = ACTION_MODES[self.action_mode]
        put(self, "active", active)
        put(self, "n_act", len(active))
        put(self, "n_obs", obs.size(len(active), self.preview_steps))
        times = self.control_period * np.arange(n_steps + self.preview_steps + 1)
        times.setflags(write=False)
        put(self, "times", times)
        self.check_dive(self.trajectory, "trajectory")
        if self.random_dive is not None:
            for key in ("start_depth", "end_depth"):
                lo, hi = self.random_dive[key]
                for depth in (lo, hi):
                    self._check_depth(f"random_dive.{key}", depth)
        reference = self.reference_of(self.trajectory)
        put(self, "reference", reference)
        z_lo, z_hi = fused_depth_range(self.sensor)
        z_lo, z_hi = min(DEPTH_BOUNDS[0], z_lo), max(DEPTH_BOUNDS[1], z_hi)
        high = np.array(
            [z_hi, math.pi, math.pi, math.pi]
            + [VELOCITY_BOUND] * 3
            + [RATE_BOUND] * 3
            + [1.0] * self.n_act
            + [self.pool_depth] * (self.preview_steps + 1)
        )
        low = -high
        low[obs.DEPTH] = z_lo
        low[obs.preview(self.n_act)] = 0.0
        for arr in (low, high):
            arr.setflags(write=False)
        put(self, "observation_low", low)
        put(self, "observation_high", high)
        put(self, "plant", perturb(self.vehicle, self.mismatch))
        check_randomized_extremes(self.vehicle, self.mismatch, self.randomize)
        put(self, "termination_penalty", self.depth_weight * 1.0)
        limit = float(self.vehicle.thrust_limit)
        put(
            self,
            "nonfinite_cost",
            self.depth_weight * self.pool_depth**2
            + self.pitch_weight * 180.0**2
            + self.thrust_weight * 4 * limit**2,
        )
        put(self, "n_normals", N_NORMALS_GM if self.gauss_markov else N_NORMALS)
        put(self, "faulty", self.sensor.dropout_rate > 0.0 or self.sensor.corrupt_rate > 0.0)

    # ----------------------------------------------------------------- helpers
    def _check_depth(self, name: str, depth: float) -> None:
        if not 0.0 < depth < self.pool_depth:
            raise ParameterError(
                f"{name} must lie in (0, pool_depth) = (0, {self.pool_depth}) m, got {depth}"
            )
        deepest = measurable_depth(self.sensor)
        if depth > deepest:
            raise ParameterError(
                f"{name} = {depth} m lies below the deepest CG depth the pressure sensors "
                f"can measure, sensor.max_depth - (shallowest mounting offset) = {deepest:.4g} m "
                f"(readings saturate at sensor.max_depth = {self.sensor.max_depth} m); raise "
                "sensor.max_depth or choose a shallower reference"
            )

    def check_dive(self, trajectory: LSPB, name: str = "trajectory") -> None:
        """Raise :class:`ParameterError` unless ``trajectory`` stays in the pool and in the
        depth range the pressure sensors can measure."""
        self._check_depth(f"{name}.start_depth", trajectory.start_depth)
        self._check_depth(f"{name}.end_depth", trajectory.end_depth)

    def reference_of(self, trajectory: LSPB) -> np.ndarray:
        """The reference depth (m) of ``trajectory`` at every control step of an episode and
        the preview after its end (read-only, ``n_steps + preview_steps + 1`` values)."""
        ref = trajectory(self.times)[0]
        ref.setflags(write=False)
        return ref

    @property
    def gauss_markov(self) -> bool:
        """Whether the current has a Gauss-Markov part."""
        return self.current is not None and self.current["gauss_markov_std"] > 0.0

    @property
    def factor_keys(self) -> tuple[str, ...]:
        """The names of the plant factors, in the order of ``info["plant_factors"]``."""
        return tuple(MISMATCH_FIELDS)

    def kernel_constants(self) -> np.ndarray:
        """The task's constants as the vector ``cfg`` that :mod:`rov_gym.kernel` reads
        (:func:`rov_gym.kernel_layout.task_constants`)."""
        return task_constants(self)


#: The env's keyword arguments, declared once: the parameters of
#: :meth:`TaskConfig.from_kwargs` (the single and the batched env take these, and
#: ``render_mode``).
ENV_KWARGS: tuple[str, ...] = tuple(inspect.signature(TaskConfig.from_kwargs).parameters)


class ConfigAttributes:
    """Mixin of the envs: the task's arguments and derived values (``vehicle``,
    ``control_period``, ``n_steps``, ...) read through from ``self.config`` (a
    :class:`TaskConfig`), for names the object itself lacks.

    Why a forwarded read: ``env.unwrapped.control_period`` and the like are how users and
    the agents read the task, and the single and the batched env must answer alike; the
    config is the one place those values live, so neither env copies (and can drift from)
    its fields."""

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or name == "config":
            raise AttributeError(name)
        try:
            config = object.__getattribute__(self, "config")
            return getattr(config, name)
        except AttributeError:
            raise AttributeError(
                f"{type(self).__name__!r} object has no attribute {name!r}"
            ) from None
