"""PoseiBoT's instruments: four pressure sensors for depth, plus attitude, rates and velocity.

Depth (paper, Sec. V): "The z position is estimated through the use of four
pressure sensors located on the underside of PoseiBoT. ... a median filter was
used for the pressure sensors, and the intermediate outputs of this filter were
averaged. The depth sensor is calibrated for a maximum pressure equal at 5 m."

Each sensor ``i`` sits at ``r_i`` in the body frame and reads the hydrostatic
pressure at its own depth, expressed in metres of water,

.. math::  d_i = z + [R(\\Theta) r_i]_z = z - x_i \\sin\\theta + y_i \\cos\\theta\\sin\\phi
           + z_i \\cos\\theta\\cos\\phi,

so that roll and pitch shift the four readings apart. A reading is ``d_i`` plus
a bias and Gaussian noise, saturated to the calibrated range ``[0, max_depth]``
and quantised to the converter's resolution. A communication error either
drops the reading (the microcontroller keeps the last value it received from
that sensor: a stale reading) or corrupts it (a value uniformly distributed
over the range). The estimate of the CG depth removes each sensor's mounting
offset ``z_i`` (as if level), sorts the four, and averages the two middle
values: the median filter of four with its intermediate outputs averaged,
which rejects one bad sensor out of four.

Attitude. The paper describes the median filter and nothing else, so by default the
fusion is that filter alone: removing ``z_i`` as if level leaves, for the symmetric
default layout, a bias of ``z_i (cos(theta) cos(phi) - 1)`` in the estimate, -3 mm at
10 degrees and -12 mm at 20 degrees of pitch or roll (the ``x_i`` and ``y_i`` terms
cancel between the two middle readings). The task holds pitch near zero, where the
bias is below 0.1 mm. ``attitude_compensation=True`` removes ``[R(Theta_m) r_i]_z``
with the measured roll and pitch instead (each reading referred to the CG), which
removes the bias and adds the AHRS noise times the lever arms. The arithmetic is
:func:`rov_gym.kernel.observe`, the one definition both envs step with.

A reading saturates at ``max_depth``, so the deepest CG depth the fused estimate can
show is ``max_depth - max_i z_i`` (4.8 m by default): :class:`rov_gym.config.TaskConfig`
refuses a reference deeper than that (:func:`measurable_depth`).

All randomness comes from the generator passed in (the env's ``np_random``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rov_gym.errors import ParameterError, check_array, check_range, params_from_mapping

#: Default sensor positions (m, body frame): the four corners of the underside.
DEFAULT_SENSOR_POSITIONS = (
    (0.30, 0.15, 0.20),
    (0.30, -0.15, 0.20),
    (-0.30, 0.15, 0.20),
    (-0.30, -0.15, 0.20),
)


@dataclass(frozen=True)
class SensorParams:
    """Noise and faults of the vehicle's instruments. Defaults are the nominal sensors.

    None of these values is given by the paper; each default states its reason.
    """

    depth_positions: tuple = DEFAULT_SENSOR_POSITIONS
    """Positions of the four pressure sensors in the body frame (m), 4x3. Default: the
    corners of the underside, +-0.30 m along x_b and +-0.15 m along y_b, 0.20 m below the CG."""

    depth_noise_std: float = 0.02
    """Standard deviation of each pressure sensor's noise (m of water). Default 2 cm, of the
    order of a small pressure sensor's noise in a pool with surface waves."""

    depth_bias: float = 0.0
    """Constant offset added to every pressure reading (m), e.g. a drifted calibration."""

    depth_resolution: float = 5.0 / 4096
    """Quantisation step of a reading (m): a 12-bit converter over the 5 m range."""

    max_depth: float = 5.0
    """Calibrated range (m): readings saturate at 0 and at this depth (the paper's 5 m pool)."""

    dropout_rate: float = 0.0
    """Probability per sensor and step that a reading is lost and the previous one is kept
    (a stale reading). Default 0: the paper names communication errors only for its pool
    tests, not for its simulations."""

    corrupt_rate: float = 0.0
    """Probability per sensor and step that a reading is corrupted into a uniformly random
    value in ``[0, max_depth]``. Default 0, as ``dropout_rate``."""

    attitude_noise_std: float = 0.00175
    """Standard deviation of roll, pitch and yaw noise (rad). Default 0.1 deg, a MEMS AHRS."""

    pitch_bias: float = 0.0
    """Constant offset of the measured pitch (rad), e.g. a misaligned IMU."""

    rate_noise_std: float = 0.005
    """Standard deviation of the noise on p, q, r (rad/s): a MEMS gyroscope at 10 Hz."""

    velocity_noise_std: float = 0.005
    """Standard deviation of the noise on u, v, w (m/s). The paper treats (u, w) as measured."""

    attitude_compensation: bool = False
    """Refer each pressure reading to the CG with the measured roll and pitch before the
    median (True), or remove the mounting offsets as if level, as the paper's filter
    does (False, the default; see the module docstring for the bias it leaves)."""

    def __post_init__(self) -> None:
        pos = check_array("depth_positions", self.depth_positions, (4, 3), low=-10.0, high=10.0)
        object.__setattr__(self, "depth_positions", tuple(map(tuple, pos.tolist())))
        for name, high in (
            ("depth_noise_std", 10.0),
            ("attitude_noise_std", 1.0),
            ("rate_noise_std", 10.0),
            ("velocity_noise_std", 10.0),
        ):
            check_range(name, getattr(self, name), low=0.0, high=high)
        check_range("max_depth", self.max_depth, low=0.0, low_inclusive=False, high=1e4, unit="m")
        check_range(
            "depth_resolution", self.depth_resolution, low=0.0, high=self.max_depth, unit="m"
        )
        check_range(
            "depth_bias", self.depth_bias, low=-self.max_depth, high=self.max_depth, unit="m"
        )
        check_range("pitch_bias", self.pitch_bias, low=-math.pi / 2, high=math.pi / 2, unit="rad")
        check_range("dropout_rate", self.dropout_rate, low=0.0, high=1.0)
        check_range("corrupt_rate", self.corrupt_rate, low=0.0, high=1.0)
        if self.dropout_rate + self.corrupt_rate > 1.0:
            raise ParameterError("dropout_rate + corrupt_rate must not exceed 1")
        if not isinstance(self.attitude_compensation, (bool, np.bool_)):
            raise ParameterError(
                f"attitude_compensation must be True or False, got {self.attitude_compensation!r}"
            )
        object.__setattr__(self, "attitude_compensation", bool(self.attitude_compensation))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | SensorParams | None) -> SensorParams:
        """Build from a mapping of field overrides (unknown keys are an error)."""
        return params_from_mapping(cls, values, "sensor")


def measurable_depth(params: SensorParams) -> float:
    """The deepest CG depth (m) the fused estimate can show: every reading saturates at
    ``max_depth``, and the shallowest-mounted sensor saturates last."""
    return params.max_depth - min(p[2] for p in params.depth_positions)


def fused_depth_range(params: SensorParams) -> tuple[float, float]:
    """The interval (m) the fused depth estimate can take: readings in ``[0, max_depth]``
    minus the mounting offsets (with attitude compensation, minus at most the sensors'
    distance from the CG)."""
    offsets = [p[2] for p in params.depth_positions]
    if params.attitude_compensation:
        reach = max(math.sqrt(x * x + y * y + z * z) for x, y, z in params.depth_positions)
        return -reach, params.max_depth + reach
    return -max(offsets), params.max_depth - min(offsets)
