"""The arena part of plant.batch_kernel (numba, cache=True): ultrasonic rangers, the boundary guard and wall
contacts, each transcribed from plant.sensors, plant.reference.guard and plant.world with the same
floating-point operations in the same order (bit-identical; tests/plant/test_batch.py runs the field)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = math.pi / 2
_NEG_HALF_PI = -math.pi / 2

# ---- columns of the per-run parameter matrix P after the kernel's own (P_ARENA.. up to N_P_ARENA) ----
P_ARENA = 66             # 1.0: walls at P_AX..P_AX+3 (xmin, ymin, xmax, ymax)
P_AX = 67
P_HALF = 71              # half the ranger cone (rad)
P_RSIG = 72              # range noise sigma (m)
P_NOECHO, P_RMIN, P_RMAX = 73, 74, 75
P_GDIST, P_GGAIN, P_RTO = 76, 77, 78
P_RX, P_RY, P_RB, P_RCB, P_RSB = 79, 85, 91, 97, 103      # six each: mount x, y, bearing, cos and sin of it
P_CHX, P_CHY = 109, 110  # chassis half length, half width
N_RANGERS = 6
N_P_ARENA = 111

# ---- columns of the state matrix S after the kernel's own ----
S_RMM = 44               # six range_mm values last received (as floats: exact integers)
S_RT, S_HASR, S_CONT, S_INC = 50, 51, 52, 53   # their time_us, any received, contacts, in contact now
N_S_ARENA = 54


@njit(cache=True)
def remainder(x, y):
    """CPython's math.remainder (m_remainder) for finite x and y != 0: exact IEEE remainder."""
    absx = abs(x)
    absy = abs(y)
    m = np.fmod(absx, absy)
    c = absy - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:
        r = m - 2.0 * np.fmod(0.5 * (absx - m), absy)
    return math.copysign(1.0, x) * r


@njit(cache=True)
def _wrap_pi(a):
    w = remainder(a, _TWO_PI)
    return _PI if w == -_PI else w


@njit(cache=True)
def _ray_to_walls(px, py, angle, half, x0, y0, x1, y1):
    """plant.sensors.ray_to_walls."""
    best = math.inf
    for j in range(4):
        if j == 0:
            h, n = px - x0, _PI
        elif j == 1:
            h, n = x1 - px, 0.0
        elif j == 2:
            h, n = py - y0, _NEG_HALF_PI
        else:
            h, n = y1 - py, _HALF_PI
        if h <= 0.0:
            return h
        off = abs(_wrap_pi(n - angle))
        if off <= half:
            dist = h
        else:
            edge = off - half
            if edge >= _HALF_PI:
                continue
            dist = h / math.cos(edge)
        if dist < best:
            best = dist
    return best


@njit(cache=True)
def set_ranges(P, S, i, er, now_us):
    """World.ranges_due + Pipeline.set_ranges: the six range_mm at the true pose, with the ping's normals er."""
    S[i, S_RT] = now_us
    S[i, S_HASR] = 1.0
    if P[i, P_ARENA] == 0.0:
        for j in range(N_RANGERS):
            S[i, S_RMM + j] = P[i, P_NOECHO]
        return
    x, y, th = S[i, 0], S[i, 1], S[i, 2]
    cs, sn = math.cos(th), math.sin(th)
    half = P[i, P_HALF]
    x0, y0, x1, y1 = P[i, P_AX], P[i, P_AX + 1], P[i, P_AX + 2], P[i, P_AX + 3]
    for j in range(N_RANGERS):
        mx, my = P[i, P_RX + j], P[i, P_RY + j]
        d = _ray_to_walls(x + cs * mx - sn * my, y + sn * mx + cs * my, th + P[i, P_RB + j], half, x0, y0, x1, y1)
        if P[i, P_NOISE_FLAG] != 0.0 and math.isfinite(d):
            d = d + P[i, P_RSIG] * er[j]
        # encode_range
        if not math.isfinite(d):
            mm = P[i, P_NOECHO]
        else:
            mm = math.floor(d * 1000.0 / 3.0 + 0.5) * 3.0
            if mm > P[i, P_RMAX]:
                mm = P[i, P_NOECHO]
            else:
                mm = float(np.int64(max(mm, P[i, P_RMIN])))
        S[i, S_RMM + j] = mm


P_NOISE_FLAG = 16        # the kernel's P_NOISE (sensor noise on)


@njit(cache=True)
def guard(P, S, i, f0, f1, now_us, cs, sn):
    """plant.reference.guard.apply on (f0, f1) with cs, sn = cos, sin of the estimated heading:
    (f0, f1, a ranger acted, the ranges are stale)."""
    if S[i, S_HASR] == 0.0:
        return f0, f1, False, False
    if ranges_stale(P, S, i, now_us):
        return f0, f1, False, True
    acted = False
    lo, no_echo, dist = P[i, P_RMIN], P[i, P_NOECHO], P[i, P_GDIST]
    for j in range(N_RANGERS):
        mm = S[i, S_RMM + j]
        if not (lo <= mm < no_echo):
            continue
        d = mm / 1000.0
        if d >= dist:
            continue
        cb, sb = P[i, P_RCB + j], P[i, P_RSB + j]
        u0, u1 = cs * cb - sn * sb, sn * cb + cs * sb
        push = f0 * u0 + f1 * u1
        if push > 0.0:
            f0 -= push * u0
            f1 -= push * u1
        k = P[i, P_GGAIN] * (dist - d)
        f0 -= k * u0
        f1 -= k * u1
        acted = True
    return f0, f1, acted, False


@njit(cache=True)
def ranges_stale(P, S, i, now_us):
    """The last HIL_RANGES is older than RANGE_TIMEOUT (none yet: not stale, the guard is off)."""
    if S[i, S_HASR] == 0.0:
        return False
    return ((np.int64(now_us) - np.int64(S[i, S_RT])) & 0xFFFFFFFF) * 1e-6 > P[i, P_RTO]


@njit(cache=True)
def corner_contact(P, S, i):
    """World._corner_contact: a chassis corner at or beyond a wall."""
    if P[i, P_ARENA] == 0.0:
        return False
    x, y, th = S[i, 0], S[i, 1], S[i, 2]
    cs, sn = math.cos(th), math.sin(th)
    x0, y0, x1, y1 = P[i, P_AX], P[i, P_AX + 1], P[i, P_AX + 2], P[i, P_AX + 3]
    for a in range(2):
        sx = -1.0 if a == 0 else 1.0
        for b in range(2):
            sy = -1.0 if b == 0 else 1.0
            bx, by = sx * P[i, P_CHX], sy * P[i, P_CHY]
            px, py = x + cs * bx - sn * by, y + sn * bx + cs * by
            if px <= x0 or px >= x1 or py <= y0 or py >= y1:
                return True
    return False


@njit(cache=True)
def count_contact(P, S, i):
    """After World.advance: count a new contact."""
    if P[i, P_ARENA] == 0.0:
        return
    c = corner_contact(P, S, i)
    if c and S[i, S_INC] == 0.0:
        S[i, S_CONT] += 1.0
    S[i, S_INC] = 1.0 if c else 0.0
