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
    Lt = L * t2            # b0 + J1_i b1 + J2_i L t2 with J = +-1: the signs are exact in IEEE arithmetic
    return (b0 - b1 - Lt, b0 + b1 + Lt, b0 + b1 - Lt, b0 - b1 + Lt)


def friction_comp(theta: float, vr: Sequence[float], params: ControllerParams) -> tuple:
    """FRIC * sgn(wd_i) with wd = (1/r) J R^T vr, zero inside FRIC_DEADBAND."""
    L, r = params.lever, params.R_WHEEL
    cs, sn = math.cos(theta), math.sin(theta)
    b0, b1 = cs * vr[0] + sn * vr[1], -sn * vr[0] + cs * vr[1]
    Lw = L * vr[2]
    f, db = params.FRIC, params.FRIC_DEADBAND * r
    nf = -f
    wd0, wd1, wd2, wd3 = b0 - b1 - Lw, b0 + b1 + Lw, b0 + b1 - Lw, b0 - b1 + Lw   # r * wd_i
    return (0.0 if abs(wd0) < db else (f if wd0 > 0.0 else nf),
            0.0 if abs(wd1) < db else (f if wd1 > 0.0 else nf),
            0.0 if abs(wd2) < db else (f if wd2 > 0.0 else nf),
            0.0 if abs(wd3) < db else (f if wd3 > 0.0 else nf))


def wheel_torques(tb: Sequence[float], theta: float, vr: Sequence[float], params: ControllerParams) -> AllocationOutput:
    """tau_bar -> clipped wheel torques T_i = r (tau_i + friction compensation)."""
    tau = min_norm_tau(tb, theta, params.lever)
    fc = friction_comp(theta, vr, params)
    lim = params.TAU_MAX
    r = params.R_WHEEL
    T0, T1, T2, T3 = r * (tau[0] + fc[0]), r * (tau[1] + fc[1]), r * (tau[2] + fc[2]), r * (tau[3] + fc[3])
    nlim = -lim
    if nlim <= T0 <= lim and nlim <= T1 <= lim and nlim <= T2 <= lim and nlim <= T3 <= lim:
        return AllocationOutput((T0, T1, T2, T3), False)
    out, sat = [], False
    for T in (T0, T1, T2, T3):
        if T > lim:
            T, sat = lim, True
        elif T < nlim:
            T, sat = nlim, True
        out.append(T)
    return AllocationOutput(tuple(out), sat)
