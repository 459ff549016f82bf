"""Stage 4, allocation: minimum-norm wheel torques, friction compensation, saturation (PIPELINE.md stage 4)."""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

from ..params import ControllerParams

J1 = (-1.0, 1.0, 1.0, -1.0)
J2 = (-1.0, 1.0, -1.0, 1.0)


class AllocationOutput(NamedTuple):
    """Wheel torques T_i (N.m, after clipping) and whether any was clipped."""

    torque: tuple
    saturated: bool


def min_norm_tau(tb: Sequence[float], theta: float, L: float) -> tuple:
    """Minimum-norm tau (N) with X(theta)^T tau = tb, using X^T X = diag(4, 4, 4 L^2)."""
    t0, t1, t2 = tb[0] / 4.0, tb[1] / 4.0, tb[2] / (4.0 * L * L)
    cs, sn = math.cos(theta), math.sin(theta)
    b0, b1 = cs * t0 + sn * t1, -sn * t0 + cs * t1
    return tuple(b0 + J1[i] * b1 + J2[i] * L * t2 for i in range(4))


def friction_comp(theta: float, vr: Sequence[float], params: ControllerParams) -> tuple:
    """FRIC * sgn(wd_i) with wd = (1/r) J R^T vr, zero inside FRIC_DEADBAND."""
    L, r = params.lever, params.R_WHEEL
    cs, sn = math.cos(theta), math.sin(theta)
    b0, b1 = cs * vr[0] + sn * vr[1], -sn * vr[0] + cs * vr[1]
    Lw = L * vr[2]
    f, db = params.FRIC, params.FRIC_DEADBAND * r
    out = []
    for wd in (b0 - b1 - Lw, b0 + b1 + Lw, b0 + b1 - Lw, b0 - b1 + Lw):   # r * wd_i
        out.append(0.0 if abs(wd) < db else (f if wd > 0.0 else -f))
    return tuple(out)


def wheel_torques(tb: Sequence[float], theta: float, vr: Sequence[float], params: ControllerParams) -> AllocationOutput:
    """tau_bar -> clipped wheel torques T_i = r (tau_i + friction compensation)."""
    tau = min_norm_tau(tb, theta, params.lever)
    fc = friction_comp(theta, vr, params)
    lim = params.TAU_MAX
    out, sat = [], False
    for i in range(4):
        T = params.R_WHEEL * (tau[i] + fc[i])
        if T > lim:
            T, sat = lim, True
        elif T < -lim:
            T, sat = -lim, True
        out.append(T)
    return AllocationOutput(tuple(out), sat)
