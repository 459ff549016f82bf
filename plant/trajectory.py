"""Waypoints -> C2 desired trajectory p_r(t) = (x, y, theta) by stop-and-go segments.

Collinear waypoints are merged; each straight leg (and each in-place turn of the
"tangent" heading rule) is a rest-to-rest move whose speed ramps with a smoothstep
v = V (3u^2 - 2u^3) over T_ramp = 1.5 V / a_max, so speed and acceleration are
continuous everywhere (zero at every join) and |a| <= a_max. Jerk is bounded but
steps at ramp ends. Legs too short to reach V use a lower peak speed.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

from .errors import ScenarioError

HEADING_RULES = ("constant", "tangent")
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class TrajectoryConfig:
    """Speed limits and heading rule of the generator (translation m/s, m/s^2; heading rad/s, rad/s^2)."""

    cruise_speed: float = 0.5
    accel_limit: float = 0.25
    yaw_rate: float = 0.5
    yaw_accel: float = 0.5
    heading_rule: str = "tangent"
    start_heading: float = 0.0
    end_hold_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("cruise_speed", "accel_limit", "yaw_rate", "yaw_accel"):
            if not getattr(self, name) > 0.0:
                raise ScenarioError(f"trajectory {name}={getattr(self, name)!r} must be > 0")
        if self.heading_rule not in HEADING_RULES:
            raise ScenarioError(f"unknown heading_rule {self.heading_rule!r}; use one of {', '.join(HEADING_RULES)}")
        if self.end_hold_s < 0.0:
            raise ScenarioError(f"end_hold_s={self.end_hold_s!r} must be >= 0")


@dataclass(frozen=True)
class _Move:
    """One rest-to-rest move from pose a along unit direction (in x, y, theta) by distance D."""

    t0: float
    a: Vec3
    u: Vec3
    D: float
    V: float
    Tr: float
    T: float


def _profile(D: float, vmax: float, amax: float) -> tuple[float, float, float]:
    """Peak speed V, ramp time Tr, total time T of a smoothstep rest-to-rest move over D."""
    V = vmax
    if V * 1.5 * V / amax > D:      # the two ramps alone cover V * Tr = 1.5 V^2 / a_max
        V = math.sqrt(D * amax / 1.5)
    Tr = 1.5 * V / amax
    return V, Tr, D / V + Tr


def _progress(m: _Move, tau: float) -> tuple[float, float, float]:
    """Distance, speed and acceleration along a move at local time tau in [0, T]."""
    V, Tr, T = m.V, m.Tr, m.T
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= T:
        return m.D, 0.0, 0.0
    if tau < Tr:
        u = tau / Tr
        return V * Tr * (u ** 3 - 0.5 * u ** 4), V * (3 * u * u - 2 * u ** 3), V * 6 * u * (1 - u) / Tr
    if tau > T - Tr:
        u = (T - tau) / Tr
        return m.D - V * Tr * (u ** 3 - 0.5 * u ** 4), V * (3 * u * u - 2 * u ** 3), -V * 6 * u * (1 - u) / Tr
    half = 0.5 * V * Tr
    return half + V * (tau - Tr), V, 0.0


def merge_collinear(points: Sequence[tuple[float, float]], tol: float = 1e-9) -> list[tuple[float, float]]:
    """Drop repeated points and interior points on a straight line with their neighbours (same direction)."""
    pts: list[tuple[float, float]] = []
    for p in points:
        if not pts or math.hypot(p[0] - pts[-1][0], p[1] - pts[-1][1]) > tol:
            pts.append((float(p[0]), float(p[1])))
    out = pts[:1]
    for i in range(1, len(pts) - 1):
        a, b, c = out[-1], pts[i], pts[i + 1]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1])
        if abs(cross) > tol * max(1.0, math.hypot(c[0] - a[0], c[1] - a[1])) or dot < 0:
            out.append(b)
    if len(pts) > 1:
        out.append(pts[-1])
    return out


class Trajectory:
    """A C2 desired trajectory through waypoints; sample(t) -> (p, v, a) as 3-tuples."""

    def __init__(self, waypoints: Sequence[tuple[float, float]], config: TrajectoryConfig = TrajectoryConfig()):
        """Build the stop-and-go moves; raises ScenarioError on fewer than 2 distinct waypoints."""
        pts = merge_collinear(waypoints)
        if len(pts) < 2:
            raise ScenarioError("a trajectory needs at least 2 distinct waypoints; add waypoints")
        self.config = config
        self.waypoints = pts
        moves: list[_Move] = []
        t = 0.0
        th = float(config.start_heading)
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
            dx, dy = x1 - x0, y1 - y0
            if config.heading_rule == "tangent":
                target = math.atan2(dy, dx)
                dth = math.remainder(target - th, 2 * math.pi)
                if abs(dth) > 1e-12:
                    V, Tr, T = _profile(abs(dth), config.yaw_rate, config.yaw_accel)
                    moves.append(_Move(t, (x0, y0, th), (0.0, 0.0, math.copysign(1.0, dth)), abs(dth), V, Tr, T))
                    t += T
                    th += dth
            D = math.hypot(dx, dy)
            V, Tr, T = _profile(D, config.cruise_speed, config.accel_limit)
            moves.append(_Move(t, (x0, y0, th), (dx / D, dy / D, 0.0), D, V, Tr, T))
            t += T
        self._moves = moves
        self._starts = [m.t0 for m in moves]
        self._last_move = 0          # sample()'s cache of the move it last used (a lookup hint, not state)
        self._end_pose: Vec3 = (pts[-1][0], pts[-1][1], th)
        self.motion_s = t
        self.duration_s = t + config.end_hold_s

    @property
    def start_pose(self) -> Vec3:
        """Desired pose at t = 0."""
        return self._moves[0].a

    @property
    def joins_s(self) -> list[float]:
        """Times at which one move ends and the next begins (for C2 checks)."""
        return self._starts[1:] + [self.motion_s]

    def sample(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Desired pose, velocity, acceleration at time t (s); holds the end pose after the last move."""
        if t >= self.motion_s:
            return self._end_pose, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        starts = self._starts
        i = self._last_move          # the move of the previous call: checked, else found by bisection
        if not (starts[i] <= t and (i + 1 == len(starts) or t < starts[i + 1])):
            i = bisect.bisect_right(starts, t) - 1
            if i < 0:
                return self._moves[0].a, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
            self._last_move = i
        m = self._moves[i]
        d, v, a = _progress(m, t - m.t0)
        u0, u1, u2 = m.u
        p0 = m.a
        return ((p0[0] + d * u0, p0[1] + d * u1, p0[2] + d * u2),
                (v * u0, v * u1, v * u2), (a * u0, a * u1, a * u2))
