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

All randomness comes from the generator passed in (the env's ``np_random``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rov_gym.errors import ParameterError, check_range, params_from_mapping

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

    def __post_init__(self) -> None:
        pos = np.asarray(self.depth_positions, dtype=float)
        if pos.shape != (4, 3) or not np.all(np.isfinite(pos)):
            raise ParameterError(
                f"depth_positions must be a finite 4x3 array, got shape {pos.shape}"
            )
        object.__setattr__(self, "depth_positions", tuple(map(tuple, pos.tolist())))
        for name in (
            "depth_noise_std",
            "attitude_noise_std",
            "rate_noise_std",
            "velocity_noise_std",
        ):
            check_range(name, getattr(self, name), low=0.0)
        check_range("depth_resolution", self.depth_resolution, low=0.0, unit="m")
        check_range("max_depth", self.max_depth, low=0.0, low_inclusive=False, unit="m")
        check_range(
            "depth_bias", self.depth_bias, low=-self.max_depth, high=self.max_depth, unit="m"
        )
        check_range("pitch_bias", self.pitch_bias, low=-math.pi / 2, high=math.pi / 2, unit="rad")
        check_range("dropout_rate", self.dropout_rate, low=0.0, high=1.0)
        check_range("corrupt_rate", self.corrupt_rate, low=0.0, high=1.0)
        if self.dropout_rate + self.corrupt_rate > 1.0:
            raise ParameterError("dropout_rate + corrupt_rate must not exceed 1")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | SensorParams | None) -> SensorParams:
        """Build from a mapping of field overrides (unknown keys are an error)."""
        return params_from_mapping(cls, values, "sensor")


def sensor_depths(
    positions: Sequence[Sequence[float]], z: float, phi: float, theta: float
) -> list[float]:
    """True depth (m) of each pressure sensor for CG depth ``z`` and roll, pitch (rad)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    a, b, c = -st, ct * sf, ct * cf
    return [z + a * x + b * y + c * zz for x, y, zz in positions]


def fuse_depth(readings: Sequence[float], offsets: Sequence[float]) -> float:
    """CG depth from four readings: remove mounting offsets, average the two middle values."""
    r0, r1, r2, r3 = readings
    o0, o1, o2, o3 = offsets
    a, b, c, d = r0 - o0, r1 - o1, r2 - o2, r3 - o3
    lo1, hi1 = (a, b) if a <= b else (b, a)
    lo2, hi2 = (c, d) if c <= d else (d, c)
    # the two middle order statistics of four: the larger low and the smaller high
    return 0.5 * ((lo1 if lo1 >= lo2 else lo2) + (hi1 if hi1 <= hi2 else hi2))


class DepthSensorArray:
    """The four pressure sensors with their memory of the last reading each (for dropouts)."""

    def __init__(self, params: SensorParams) -> None:
        self.params = params
        self._positions = params.depth_positions
        self._offsets = tuple(p[2] for p in params.depth_positions)
        self._last = [0.0, 0.0, 0.0, 0.0]
        self.faulty = params.dropout_rate > 0.0 or params.corrupt_rate > 0.0
        self.readings = [0.0, 0.0, 0.0, 0.0]

    def reset(self, z: float, phi: float, theta: float) -> None:
        """Fill the sensors' memory with the noise-free readings of the starting pose."""
        p = self.params
        self._last = [
            quantise(d, p.depth_resolution, p.max_depth)
            for d in sensor_depths(self._positions, z, phi, theta)
        ]

    def read(
        self,
        z: float,
        phi: float,
        theta: float,
        noise: Sequence[float],
        uniform: Sequence[float] | None = None,
    ) -> float:
        """Depth estimate (m) for the true pose; the raw readings are left in ``readings``.

        ``noise`` holds four standard-normal draws (one per sensor); ``uniform``
        eight uniform draws in [0, 1) that decide and shape communication
        errors, needed only when a fault rate is non-zero.
        """
        p = self.params
        sd, bias, res, top = p.depth_noise_std, p.depth_bias, p.depth_resolution, p.max_depth
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        a, b, c = -st, ct * sf, ct * cf
        # the four readings written out (the sums of sensor_depths, then bias and noise),
        # each saturated to [0, top] and quantised as quantise() does
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = self._positions
        r0 = z + a * x0 + b * y0 + c * z0 + bias + sd * noise[0]
        r1 = z + a * x1 + b * y1 + c * z1 + bias + sd * noise[1]
        r2 = z + a * x2 + b * y2 + c * z2 + bias + sd * noise[2]
        r3 = z + a * x3 + b * y3 + c * z3 + bias + sd * noise[3]
        r0 = 0.0 if r0 < 0.0 else (top if r0 > top else r0)
        r1 = 0.0 if r1 < 0.0 else (top if r1 > top else r1)
        r2 = 0.0 if r2 < 0.0 else (top if r2 > top else r2)
        r3 = 0.0 if r3 < 0.0 else (top if r3 > top else r3)
        if res > 0.0:
            floor = math.floor
            r0 = floor(r0 / res + 0.5) * res
            r1 = floor(r1 / res + 0.5) * res
            r2 = floor(r2 / res + 0.5) * res
            r3 = floor(r3 / res + 0.5) * res
        readings = [r0, r1, r2, r3]
        if self.faulty:
            drop, bad = p.dropout_rate, p.dropout_rate + p.corrupt_rate
            for i in range(4):
                if uniform[i] < drop:
                    readings[i] = self._last[i]
                elif uniform[i] < bad:
                    readings[i] = quantise(uniform[4 + i] * top, res, top)
        self._last = self.readings = readings
        return fuse_depth(readings, self._offsets)


def quantise(value: float, resolution: float, top: float) -> float:
    """Saturate ``value`` to ``[0, top]`` and round it to a multiple of ``resolution`` (m)."""
    v = 0.0 if value < 0.0 else (top if value > top else value)
    return math.floor(v / resolution + 0.5) * resolution if resolution > 0.0 else v
