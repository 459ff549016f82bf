"""Sensor emulation in the integer units of HIL_SENSOR_FRAME / HIL_RANGES (dialect + params.toml [constants]).

IMU at the chassis centre Q: body-frame specific force (gravity +1 g on z), yaw rate, heading;
Gaussian noise, constant bias, one-pole low-pass of bandwidth_hz at the sample rate, rounding, clipping.
Rangers: shortest wall distance inside the 15 deg cone, 2-400 cm, 3 mm steps, 65535 = no echo.
Encoders: floor(psi * CPR / 2 pi) as wrapped int32 (the truth of the wheel angle, no noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .errors import ConfigError
from .params import HilConstants

INT16_MIN, INT16_MAX = -32768, 32767


@dataclass(frozen=True)
class SensorConfig:
    """Noise and timing of the emulated sensors; noise=False turns every random term off (exact geometry)."""

    noise: bool = True
    acc_noise_mps2: float = 0.02          # white, per axis
    acc_bias_mps2: float = 0.01           # constant, drawn once per run (+-)
    gyro_noise_dps: float = 0.05
    gyro_bias_dps: float = 0.02
    heading_noise_rad: float = 0.002
    imu_bandwidth_hz: Optional[float] = 50.0   # one-pole low-pass on acc and gyro (None = off)
    range_noise_m: float = 0.003
    ping_rate_hz: float = 20.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.ping_rate_hz > 0.0:
            raise ConfigError(f"ping_rate_hz={self.ping_rate_hz!r} must be > 0, e.g. 20")
        if self.imu_bandwidth_hz is not None and not self.imu_bandwidth_hz > 0.0:
            raise ConfigError(f"imu_bandwidth_hz={self.imu_bandwidth_hz!r} must be > 0 or None (filter off)")
        for name in ("acc_noise_mps2", "acc_bias_mps2", "gyro_noise_dps", "gyro_bias_dps", "heading_noise_rad", "range_noise_m"):
            if getattr(self, name) < 0.0:
                raise ConfigError(f"{name}={getattr(self, name)!r} must be >= 0")


def clip_int16(v: float) -> int:
    """Round to nearest and saturate to int16."""
    n = int(math.floor(v + 0.5))
    return INT16_MIN if n < INT16_MIN else INT16_MAX if n > INT16_MAX else n


def wrap_pi(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def encode_imu(acc_body: Sequence[float], gyro_z_rad: float, heading_rad: float, c: HilConstants) -> tuple[tuple[int, int, int], int, int]:
    """Quantize IMU values: specific force (m/s^2, body xyz) -> LSB, yaw rate (rad/s) -> LSB, heading (rad) -> LSB."""
    k_acc = c.ACC_LSB_PER_G / c.GRAVITY
    vals = [acc_body[0] * k_acc, acc_body[1] * k_acc, acc_body[2] * k_acc,
            math.degrees(gyro_z_rad) * c.GYRO_LSB_PER_DPS]
    out = []
    floor = math.floor
    for v in vals:
        n = int(floor(v + 0.5))
        out.append(INT16_MIN if n < INT16_MIN else INT16_MAX if n > INT16_MAX else n)
    return (out[0], out[1], out[2]), out[3], encode_heading(heading_rad, c)


def encode_heading(heading_rad: float, c: HilConstants) -> int:
    """Heading (rad) -> the IMU's binary angle: nearest LSB, wrapped as an int16 (+pi reads -32768)."""
    n = int(math.floor(heading_rad / c.HEADING_RAD_PER_LSB + 0.5))
    return ((n + 32768) & 0xFFFF) - 32768


def encoder_ticks(psi_rad: float, cpr: float) -> int:
    """Cumulative ticks floor(psi CPR / 2 pi), wrapped to int32 like the board's counter."""
    n = math.floor(psi_rad * cpr / (2.0 * math.pi))
    return ((n + 2 ** 31) % 2 ** 32) - 2 ** 31


def ray_to_walls(px: float, py: float, angle: float, half_cone: float, arena: Sequence[float]) -> float:
    """Shortest distance from (px, py) to the arena's walls (lines x = xmin, xmax, y = ymin, ymax) over rays
    within +-half_cone of angle; inf if no wall lies in the cone. Negative when the point is outside a wall."""
    xmin, ymin, xmax, ymax = arena
    best = math.inf
    # (perpendicular distance, direction of the wall normal seen from the point)
    for h, n in ((px - xmin, math.pi), (xmax - px, 0.0), (py - ymin, -math.pi / 2), (ymax - py, math.pi / 2)):
        if h <= 0.0:
            return h
        off = abs(wrap_pi(n - angle))
        if off <= half_cone:
            dist = h
        else:
            edge = off - half_cone
            if edge >= math.pi / 2:
                continue
            dist = h / math.cos(edge)
        if dist < best:
            best = dist
    return best


def ranger_distances(pose: Sequence[float], arena: Optional[Sequence[float]], c: HilConstants) -> list[float]:
    """Exact geometric distance (m) each ranger sees (inf = nothing in the cone), in HIL_RANGES order."""
    if arena is None:
        return [math.inf] * len(c.RANGER_X)
    x, y, th = pose
    cs, sn = math.cos(th), math.sin(th)
    half = math.radians(c.RANGER_CONE_DEG) / 2.0
    out = []
    for mx, my, b in zip(c.RANGER_X, c.RANGER_Y, c.RANGER_BEARING):
        out.append(ray_to_walls(x + cs * mx - sn * my, y + sn * mx + cs * my, th + b, half, arena))
    return out


def encode_range(dist_m: float, c: HilConstants, resolution_mm: float = 3.0) -> int:
    """Distance (m) -> range_mm: 3 mm steps, below 2 cm reads RANGE_MIN_MM, beyond 4 m no echo."""
    if not math.isfinite(dist_m):
        return int(c.RANGE_NO_ECHO)
    mm = math.floor(dist_m * 1000.0 / resolution_mm + 0.5) * resolution_mm
    if mm > c.RANGE_MAX_MM:
        return int(c.RANGE_NO_ECHO)
    return int(max(mm, c.RANGE_MIN_MM))


class SensorSuite:
    """Stateful sensor emulation of one run: seeded noise, biases, IMU filter state, ping timing."""

    def __init__(self, config: SensorConfig, constants: HilConstants, cpr: float, sample_rate_hz: float):
        """Draw the run's biases from the seed and clear the filter."""
        self.config, self.constants, self.cpr = config, constants, cpr
        self.rng = np.random.default_rng(config.seed + 7919)
        n = config.noise
        self.acc_bias = tuple(float(v) for v in self.rng.uniform(-1, 1, 3) * config.acc_bias_mps2) if n else (0.0, 0.0, 0.0)
        self.gyro_bias = math.radians(float(self.rng.uniform(-1, 1)) * config.gyro_bias_dps) if n else 0.0
        bw = config.imu_bandwidth_hz
        self.alpha = 1.0 if bw is None else 1.0 - math.exp(-2.0 * math.pi * bw / sample_rate_hz)
        self._filt: Optional[tuple] = None
        self._noise: list = []
        c = constants
        # hot-path constants, each the same float the plain formulas compute per sample
        self._gyro_sigma = math.radians(config.gyro_noise_dps)
        self._k_acc = c.ACC_LSB_PER_G / c.GRAVITY
        self._rad_per_lsb = c.HEADING_RAD_PER_LSB
        self._k_enc = cpr / (2.0 * math.pi)

    def _normals(self) -> list:
        """Five standard normals for one IMU sample (drawn from the run's rng in blocks, for speed)."""
        if not self._noise:
            self._noise = self.rng.standard_normal((1024, 5)).tolist()
            self._noise.reverse()
        return self._noise.pop()

    def imu(self, acc_world_xy: Sequence[float], theta: float, omega: float) -> tuple[tuple[int, int, int], int, int]:
        """One IMU sample from the true world-frame acceleration of Q, heading and yaw rate."""
        cfg, c = self.config, self.constants
        cs, sn = math.cos(theta), math.sin(theta)
        axw, ayw = acc_world_xy[0], acc_world_xy[1]
        r0, r1, r2, r3 = cs * axw + sn * ayw, -sn * axw + cs * ayw, c.GRAVITY, omega
        f = self._filt
        if f is not None and self.alpha != 1.0:
            a = self.alpha
            f0, f1, f2, f3 = f
            r0, r1, r2, r3 = f0 + a * (r0 - f0), f1 + a * (r1 - f1), f2 + a * (r2 - f2), f3 + a * (r3 - f3)
        self._filt = (r0, r1, r2, r3)
        heading = theta
        if cfg.noise:
            e = self._normals()
            b, sa = self.acc_bias, cfg.acc_noise_mps2
            r0, r1, r2 = r0 + b[0] + sa * e[0], r1 + b[1] + sa * e[1], r2 + b[2] + sa * e[2]
            r3 = r3 + self.gyro_bias + self._gyro_sigma * e[3]
            heading = theta + cfg.heading_noise_rad * e[4]
        # encode_imu, inlined: round to nearest, saturate to int16
        floor = math.floor
        k_acc = self._k_acc
        n0 = int(floor(r0 * k_acc + 0.5))
        n1 = int(floor(r1 * k_acc + 0.5))
        n2 = int(floor(r2 * k_acc + 0.5))
        n3 = int(floor(math.degrees(r3) * c.GYRO_LSB_PER_DPS + 0.5))
        n4 = ((int(floor(heading / self._rad_per_lsb + 0.5)) + 32768) & 0xFFFF) - 32768  # encode_heading
        if not (INT16_MIN <= n0 <= INT16_MAX and INT16_MIN <= n1 <= INT16_MAX and INT16_MIN <= n2 <= INT16_MAX):
            n0, n1, n2 = (INT16_MIN if n < INT16_MIN else INT16_MAX if n > INT16_MAX else n for n in (n0, n1, n2))
        if not INT16_MIN <= n3 <= INT16_MAX:
            n3 = INT16_MIN if n3 < INT16_MIN else INT16_MAX
        return (n0, n1, n2), n3, n4

    def encoders(self, psi: Sequence[float]) -> list[int]:
        """Encoder ticks of the four wheels (same result as encoder_ticks, inlined for speed)."""
        k = self._k_enc
        floor = math.floor
        n0, n1, n2, n3 = floor(psi[0] * k), floor(psi[1] * k), floor(psi[2] * k), floor(psi[3] * k)
        lo, hi = -2 ** 31, 2 ** 31 - 1
        if lo <= n0 <= hi and lo <= n1 <= hi and lo <= n2 <= hi and lo <= n3 <= hi:
            return [n0, n1, n2, n3]
        return [((n + 2 ** 31) % 2 ** 32) - 2 ** 31 for n in (n0, n1, n2, n3)]

    def ranges(self, pose: Sequence[float], arena: Optional[Sequence[float]]) -> list[int]:
        """The six range_mm values at a pose."""
        c = self.constants
        if arena is None:            # nothing in any cone: all no echo (the noise is still drawn, same stream)
            n = len(c.RANGER_X)
            if self.config.noise:
                self.rng.standard_normal(n)
            return [int(c.RANGE_NO_ECHO)] * n
        d = ranger_distances(pose, arena, c)
        if self.config.noise:
            e = self.rng.standard_normal(len(d)).tolist()
            sigma = self.config.range_noise_m
            d = [x + sigma * ei if math.isfinite(x) else x for x, ei in zip(d, e)]
        return [encode_range(x, c) for x in d]
