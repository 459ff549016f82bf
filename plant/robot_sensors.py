"""The robot profile's sensors as the parts give them, in HIL_SENSOR_FRAME / HIL_RANGES units.

- AhrsImu: BNO055-class AHRS in IMU fusion mode. Rate and acceleration get their white noise (density x
  sqrt(fs/2) per sample) and bias first, then the part's low-pass, then int16 quantisation: the filter acts
  on the noise as it does in the part. Gyro bias = residual offset + Gauss-Markov wander (bias instability);
  the heading is the part's integral of its own compensated rate: it drifts with that bias, lags by the
  fusion latency and is quantised to 1/16 deg. The output is refreshed at rate_hz and held between.
- HcSr04Array: specular echo only when a wall's normal is within max_incidence of the beam (the perpendicular
  distance); otherwise no echo, or with multipath_prob a late two-bounce echo. Sequential firing: each ping
  waits for its echo (2 d / c, or the 38 ms timeout); readings arrive with that latency. `together` fires all
  six at once and each hears its neighbours' echoes (crosstalk). Distance from the echo time with the part's
  us/cm rule, while sound travels at c(T).
- RobotEncoders: counts per wheel revolution of the gearmotor's Hall encoder; edges above max_edge_rate_hz
  are lost (the count falls behind the wheel for good).
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from .params import HilConstants
from .profiles import EncoderParams, ImuParams, RangerParams
from .sensors import INT16_MAX, INT16_MIN, wrap_pi

_UG = 9.80665e-6


def _i16(v: float) -> int:
    n = int(math.floor(v + 0.5))
    return INT16_MIN if n < INT16_MIN else INT16_MAX if n > INT16_MAX else n


class AhrsImu:
    """One run's AHRS: call sample() once per control period with the true motion."""

    def __init__(self, p: ImuParams, c: HilConstants, call_rate_hz: float, seed: int, noise: bool = True,
                 theta0: float = 0.0):
        self.p, self.c, self.noise = p, c, noise
        self.dt = 1.0 / call_rate_hz
        self.rng = np.random.default_rng(seed + 104729)
        fs = call_rate_hz
        self.acc_sigma = p.acc_noise_ug_rthz * _UG * math.sqrt(fs / 2.0) if noise else 0.0
        self.gyro_sigma = math.radians(p.gyro_noise_dps_rthz) * math.sqrt(fs / 2.0) if noise else 0.0
        u = self.rng.uniform(-1.0, 1.0, 4)
        self.acc_offset = tuple(float(x) * p.acc_offset_mg * 1e-3 * 9.80665 for x in u[:3]) if noise else (0.0,) * 3
        self.bias0 = math.radians(float(u[3]) * p.gyro_residual_bias_dps) if noise else 0.0
        # Gauss-Markov wander: stationary sigma = bias instability / 0.664 (its Allan floor), time constant tau
        self.gm_phi = math.exp(-self.dt / p.gyro_bias_tau_s)
        sig_b = math.radians(p.gyro_bias_instability_dph / 3600.0) / 0.664 if noise else 0.0
        self.gm_q = sig_b * math.sqrt(1.0 - self.gm_phi ** 2)
        self.gm = sig_b * float(self.rng.standard_normal()) if noise else 0.0
        self.a_acc = 1.0 - math.exp(-2.0 * math.pi * p.acc_bandwidth_hz * self.dt)
        self.a_gyro = 1.0 - math.exp(-2.0 * math.pi * p.gyro_bandwidth_hz * self.dt)
        self.filt: Optional[list] = None
        self.heading_int = theta0          # the part's integrated heading (starts at the reset pose)
        self.drift = 0.0                   # its accumulated error (rad)
        n_lat = max(0, int(round(p.heading_latency_s / self.dt)))
        self.fifo = [theta0] * n_lat        # append-then-pop: a delay of n_lat samples
        self.every = max(1, int(round(call_rate_hz / p.rate_hz)))
        self.k = 0
        self.out = None
        self._block: list = []
        # the output's scale factors, computed once (the same values sample() computed per call)
        self._noise_rad, self._lsb_rad = math.radians(p.heading_noise_deg), math.radians(p.heading_lsb_deg)
        self._rad_per_lsb, self._k_acc = c.HEADING_RAD_PER_LSB, c.ACC_LSB_PER_G / c.GRAVITY

    def _normals(self) -> list:
        """Six standard normals for one call (acc xyz, gyro, bias wander, heading), drawn in blocks."""
        if not self._block:
            self._block = self.rng.standard_normal((1024, 6)).tolist()
            self._block.reverse()
        return self._block.pop()

    def rate_bias(self) -> float:
        """The gyro's present bias (rad/s)."""
        return self.bias0 + self.gm

    def sample(self, acc_world_xy: Sequence[float], theta: float, omega: float):
        """((ax, ay, az) LSB, gyro LSB, heading LSB) at this call (held between output samples)."""
        c = self.c
        cs, sn = math.cos(theta), math.sin(theta)
        ax, ay = acc_world_xy
        e = self._normals() if self.noise else (0.0,) * 6
        self.gm = self.gm_phi * self.gm + self.gm_q * e[4]
        raw = [cs * ax + sn * ay + self.acc_offset[0] + self.acc_sigma * e[0],
               -sn * ax + cs * ay + self.acc_offset[1] + self.acc_sigma * e[1],
               c.GRAVITY + self.acc_offset[2] + self.acc_sigma * e[2],
               omega + self.rate_bias() + self.gyro_sigma * e[3]]
        f = self.filt
        if f is None:
            f = raw
        else:
            aa, ag = self.a_acc, self.a_gyro
            f = [f[0] + aa * (raw[0] - f[0]), f[1] + aa * (raw[1] - f[1]), f[2] + aa * (raw[2] - f[2]),
                 f[3] + ag * (raw[3] - f[3])]
        self.filt = f
        # the fused heading: true motion plus the integral of the bias the part could not remove
        self.heading_int = wrap_pi(theta + self._drift_step())
        self.fifo.append(self.heading_int)
        delayed = self.fifo.pop(0)
        self.k += 1
        if self.out is None or (self.k - 1) % self.every == 0:
            hn = self._noise_rad * e[5]
            lsb = self._lsb_rad
            hq = math.floor((delayed + hn) / lsb + 0.5) * lsb
            n4 = ((int(math.floor(hq / self._rad_per_lsb + 0.5)) + 32768) & 0xFFFF) - 32768
            k_acc = self._k_acc
            self.out = ((_i16(f[0] * k_acc), _i16(f[1] * k_acc), _i16(f[2] * k_acc)),
                        _i16(math.degrees(f[3]) * c.GYRO_LSB_PER_DPS), n4)
        return self.out

    def _drift_step(self) -> float:
        """Accumulated heading drift (rad) after this call: the integral of the present bias."""
        self.drift += self.rate_bias() * self.dt
        return self.drift


def _walls(arena):
    xmin, ymin, xmax, ymax = arena
    # (kind, coordinate, inward-facing normal angle seen from inside = direction towards the wall)
    return (("x", xmin, math.pi), ("x", xmax, 0.0), ("y", ymin, -math.pi / 2), ("y", ymax, math.pi / 2))


def _perp(px, py, wall) -> float:
    kind, v, n = wall
    return abs((px if kind == "x" else py) - v)


def _mirror(px, py, wall):
    kind, v, _ = wall
    return (2 * v - px, py) if kind == "x" else (px, 2 * v - py)


def _ray_hit(px, py, ang, arena):
    """First wall the ray from (px, py) at ang hits inside the arena: (distance, hit point, wall) or None."""
    best = None
    dx, dy = math.cos(ang), math.sin(ang)
    for wall in _walls(arena):
        kind, v, _ = wall
        comp = dx if kind == "x" else dy
        if abs(comp) < 1e-12:
            continue
        t = (v - (px if kind == "x" else py)) / comp
        if t > 1e-9 and (best is None or t < best[0]):
            best = (t, (px + t * dx, py + t * dy), wall)
    return best


def direct_echo(px: float, py: float, bearing: float, arena, max_incidence: float) -> float:
    """Distance (m) of the specular echo: the nearest wall whose normal lies within max_incidence (rad)
    of the beam, at its perpendicular distance; inf when no wall qualifies (a smooth wall returns nothing)."""
    best = math.inf
    for wall in _walls(arena):
        h = _perp(px, py, wall)
        if abs(wrap_pi(wall[2] - bearing)) <= max_incidence and h < best:
            best = h
    return best


def multipath_echo(px: float, py: float, bearing: float, arena) -> float:
    """Half the path of the beam's two-bounce return (first wall, next wall, back to the sensor), in m."""
    hit = _ray_hit(px, py, bearing, arena)
    if hit is None:
        return math.inf
    t1, (qx, qy), wall = hit
    kind = wall[0]
    ref = math.pi - bearing if kind == "x" else -bearing
    hit2 = _ray_hit(qx, qy, ref, arena)
    if hit2 is None:
        return math.inf
    t2, (rx, ry), _ = hit2
    return 0.5 * (t1 + t2 + math.hypot(rx - px, ry - py))


class HcSr04Array:
    """Six rangers fired as the board fires them (two groups of three, each published at the end of its
    listen_s window), or in sequence, or all together; a reading is delivered after its echo time."""

    def __init__(self, p: RangerParams, c: HilConstants, seed: int, noise: bool = True):
        self.p, self.c, self.noise = p, c, noise
        self.rng = np.random.default_rng(seed + 15485863)
        self.n = len(c.RANGER_X)
        self.latest = [int(c.RANGE_NO_ECHO)] * self.n
        self.pending: list = []
        self.next_fire = 0.0
        self.idx = 0
        self.max_inc = math.radians(p.max_incidence_deg)
        self.pings = 0
        self.timeouts = 0
        self._max_m = c.RANGE_MAX_MM / 1000.0 * p.sound_speed / p.assumed_speed   # the longest reading (m)

    def _mounts(self, pose):
        x, y, th = pose
        cs, sn = math.cos(th), math.sin(th)
        c = self.c
        return [(x + cs * mx - sn * my, y + sn * mx + cs * my, th + b)
                for mx, my, b in zip(c.RANGER_X, c.RANGER_Y, c.RANGER_BEARING)]

    def true_distance(self, j: int, pose, arena) -> float:
        """The distance (m) ranger j's echo path implies (inf = no echo), one ranger fired alone."""
        px, py, b = self._mounts(pose)[j]
        d = direct_echo(px, py, b, arena, self.max_inc)
        if not math.isfinite(d) and self.p.multipath_prob > 0.0 and self.rng.random() < self.p.multipath_prob:
            d = multipath_echo(px, py, b, arena)
        return d

    def crosstalk_distances(self, pose, arena) -> list[float]:
        """All six fired together: each reads the earliest echo among its own and its neighbours' (m)."""
        mounts = self._mounts(pose)
        own = [self.true_distance(j, pose, arena) for j in range(self.n)]
        out = list(own)
        for k, (kx, ky, kb) in enumerate(mounts):
            for j, (jx, jy, jb) in enumerate(mounts):
                if j == k:
                    continue
                for wall in _walls(arena):
                    if abs(wrap_pi(wall[2] - jb)) <= self.max_inc and abs(wrap_pi(wall[2] - kb)) <= self.max_inc:
                        mx, my = _mirror(jx, jy, wall)
                        out[k] = min(out[k], 0.5 * math.hypot(kx - mx, ky - my))
        return out

    def _reading(self, d: float) -> tuple[int, float]:
        """(range_mm, echo time s) for a true distance: the part's us/cm rule on the true flight time."""
        p, c = self.p, self.c
        if not math.isfinite(d) or d > self._max_m:
            self.timeouts += 1
            return int(c.RANGE_NO_ECHO), p.timeout_s
        te = 2.0 * d / p.sound_speed
        mm = te * 1e6 / p.us_per_cm * 10.0
        if self.noise:
            mm += p.noise_mm * float(self.rng.standard_normal())
        mm = math.floor(mm / p.resolution_mm + 0.5) * p.resolution_mm
        if mm > c.RANGE_MAX_MM:
            return int(c.RANGE_NO_ECHO), te
        return int(max(mm, c.RANGE_MIN_MM)), te

    def tick(self, t: float, pose, arena) -> None:
        """Fire what is due by time t at this pose; deliver the readings whose echo has arrived."""
        if arena is None:
            return
        p = self.p
        while self.next_fire <= t + 1e-12:
            t0 = self.next_fire
            if p.fire_mode == "groups":          # the board's schedule: published at the window's end
                group = p.groups[self.idx]
                done = t0 + p.trig_s + p.listen_s
                for j in group:
                    mm, _te = self._reading(self.true_distance(j, pose, arena))
                    self.pending.append((done, j, mm))
                self.pings += len(group)
                self.idx = (self.idx + 1) % len(p.groups)
                self.next_fire = done + p.gap_s
            elif p.fire_mode == "together":
                ds = self.crosstalk_distances(pose, arena)
                longest = 0.0
                for j, d in enumerate(ds):
                    mm, te = self._reading(d)
                    self.pending.append((t0 + te, j, mm))
                    longest = max(longest, te)
                self.pings += self.n
                self.next_fire = t0 + longest + p.gap_s
            else:
                j = self.idx
                mm, te = self._reading(self.true_distance(j, pose, arena))
                self.pending.append((t0 + te, j, mm))
                self.pings += 1
                self.idx = (j + 1) % self.n
                self.next_fire = t0 + te + p.gap_s
        keep = []
        for item in self.pending:
            if item[0] <= t + 1e-12:
                self.latest[item[1]] = item[2]
            else:
                keep.append(item)
        self.pending = keep

    def ranges(self) -> list[int]:
        """The latest delivered reading of each ranger (65535 until its first echo or on a timeout)."""
        return list(self.latest)


class RobotEncoders:
    """Quadrature counts of the four wheels; edges faster than max_edge_rate_hz are lost."""

    def __init__(self, p: EncoderParams, cpr: float, dt: float):
        self.k = cpr / (2.0 * math.pi)
        self.max_step = p.max_edge_rate_hz * dt
        self.counts = [0, 0, 0, 0]
        self.seen = [0, 0, 0, 0]            # floor(psi k) at the last read
        self.lost = 0

    def read(self, psi: Sequence[float]) -> list[int]:
        """The counters after the wheels turned to psi (rad), wrapped to int32."""
        out = []
        k, seen, counts, max_step, floor = self.k, self.seen, self.counts, self.max_step, math.floor
        for i in range(4):
            n = floor(psi[i] * k)
            d = n - seen[i]
            seen[i] = n
            if abs(d) > max_step:
                kept = int(math.copysign(floor(max_step), d))
                self.lost += abs(d) - abs(kept)
                d = kept
            counts[i] = c = counts[i] + d
            out.append(((c + 2 ** 31) % 2 ** 32) - 2 ** 31)
        return out
