"""The paper plant's dynamics, compiled (numba, cache=True): the one source of its right-hand side and RK4 period.

G(p) p'' + K(p, p') p' + X^T F f = X^T tau (paper eq. 1, plant/dynamics.py has the matrix forms) in closed form,
and n classical RK4 steps with the wheel taus held. The per-run loop (plant.world.World, through plant.dynamics),
the batched loop (plant.batch_kernel) and every test call these functions; nothing else writes the formulas.
numba calls the same libm as CPython for sin, cos and tanh and, without fastmath, LLVM neither reorders nor fuses
the arithmetic, so the results are those of the plain-Python code this replaced, bit for bit
(tests/plant/paper_loop_digests.json holds its outputs; tests/plant/test_paper_dynamics_source.py compares).
The coefficients are 8 floats C[c0:c0 + 8] in plant.dynamics.PlantCoeffs order (Mt, ml, Izz, schur, L, r, fric,
fric_eps); the state is (x, y, theta, x', y', theta', psi_0..3).
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def wheels(c, s, vx, vy, w, C, c0):
    """The first half of derivs: the wheel rates psi'_0..3 and each wheel's friction fric tanh(psi' / eps) (0
    without friction), for c = cos(theta), s = sin(theta). They depend on L, r, fric, eps only, which no
    parameter variation changes: the batched loop reuses the sensor frame's values for the next period's first
    RK4 stage."""
    L, r, fric, eps = C[c0 + 4], C[c0 + 5], C[c0 + 6], C[c0 + 7]
    b0 = c * vx + s * vy
    b1 = c * vy - s * vx
    Lw = L * w
    ir = 1.0 / r
    w0 = (b0 - b1 - Lw) * ir
    w1 = (b0 + b1 + Lw) * ir
    w2 = (b0 + b1 - Lw) * ir
    w3 = (b0 - b1 + Lw) * ir
    g0 = g1 = g2 = g3 = 0.0
    if fric > 0.0:
        ie = 1.0 / eps
        g0 = fric * math.tanh(w0 * ie)
        g1 = fric * math.tanh(w1 * ie)
        g2 = fric * math.tanh(w2 * ie)
        g3 = fric * math.tanh(w3 * ie)
    return w0, w1, w2, w3, g0, g1, g2, g3


@njit(cache=True)
def accel(c, s, w, t0, t1, t2, t3, g0, g1, g2, g3, C, c0):
    """The second half of derivs: (x'', y'', theta'') from the wheel taus t (N) and the frictions g of `wheels`:
    the generalized force X^T u = R J^T u minus K p', then G a = f solved in closed form (G = [[Mt, 0, ga],
    [0, Mt, gb], [ga, gb, Izz]], ga^2 + gb^2 = 2 ml^2, schur = Izz - 2 ml^2 / Mt)."""
    Mt, ml, schur, L, fric = C[c0], C[c0 + 1], C[c0 + 3], C[c0 + 4], C[c0 + 6]
    if fric > 0.0:
        u0, u1, u2, u3 = t0 - g0, t1 - g1, t2 - g2, t3 - g3
    else:
        u0, u1, u2, u3 = t0, t1, t2, t3
    fa = u0 + u1 + u2 + u3
    fb = -u0 + u1 + u2 - u3
    ww = ml * w * w
    spc = s + c
    cms = c - s
    f0 = c * fa - s * fb + ww * cms
    f1 = s * fa + c * fb + ww * spc
    f2 = L * (-u0 + u1 - u2 + u3)
    ga = -ml * spc
    gb = ml * cms
    aw = (f2 - (ga * f0 + gb * f1) / Mt) / schur
    ax = (f0 - ga * aw) / Mt
    ay = (f1 - gb * aw) / Mt
    return ax, ay, aw


@njit(cache=True)
def derivs(th, vx, vy, w, t0, t1, t2, t3, C, c0):
    """(x'', y'', theta'', psi'_0..3) for heading th, velocity (vx, vy, w), wheel taus t0..t3 (N)."""
    c, s = math.cos(th), math.sin(th)
    w0, w1, w2, w3, g0, g1, g2, g3 = wheels(c, s, vx, vy, w, C, c0)
    ax, ay, aw = accel(c, s, w, t0, t1, t2, t3, g0, g1, g2, g3, C, c0)
    return ax, ay, aw, w0, w1, w2, w3


@njit(cache=True)
def start(s, C, c0):
    """The first RK4 stage's inputs at state s: (cos theta, sin theta, the wheel rates, the frictions)."""
    c, sn = math.cos(s[2]), math.sin(s[2])
    w0, w1, w2, w3, g0, g1, g2, g3 = wheels(c, sn, s[3], s[4], s[5], C, c0)
    return c, sn, w0, w1, w2, w3, g0, g1, g2, g3


@njit(cache=True)
def rk4(s, t0, t1, t2, t3, h, n, C, c0, first):
    """n classical RK4 steps of size h from the state s (a 10-tuple) with the taus t0..t3 (N) held: the state
    after them. first = `start` at s (the first stage's inputs)."""
    x, y, th, vx, vy, w, q0, q1, q2, q3 = s
    hh, h6 = 0.5 * h, h / 6.0
    for sub in range(n):
        if sub == 0:
            c, sn, p10, p11, p12, p13, g0, g1, g2, g3 = first
            a1x, a1y, a1w = accel(c, sn, w, t0, t1, t2, t3, g0, g1, g2, g3, C, c0)
        else:
            a1x, a1y, a1w, p10, p11, p12, p13 = derivs(th, vx, vy, w, t0, t1, t2, t3, C, c0)
        v2x, v2y, v2w = vx + hh * a1x, vy + hh * a1y, w + hh * a1w
        a2x, a2y, a2w, p20, p21, p22, p23 = derivs(th + hh * w, v2x, v2y, v2w, t0, t1, t2, t3, C, c0)
        v3x, v3y, v3w = vx + hh * a2x, vy + hh * a2y, w + hh * a2w
        a3x, a3y, a3w, p30, p31, p32, p33 = derivs(th + hh * v2w, v3x, v3y, v3w, t0, t1, t2, t3, C, c0)
        v4x, v4y, v4w = vx + h * a3x, vy + h * a3y, w + h * a3w
        a4x, a4y, a4w, p40, p41, p42, p43 = derivs(th + h * v3w, v4x, v4y, v4w, t0, t1, t2, t3, C, c0)
        x += h6 * (vx + 2.0 * (v2x + v3x) + v4x)
        y += h6 * (vy + 2.0 * (v2y + v3y) + v4y)
        th += h6 * (w + 2.0 * (v2w + v3w) + v4w)
        q0 += h6 * (p10 + 2.0 * (p20 + p30) + p40)
        q1 += h6 * (p11 + 2.0 * (p21 + p31) + p41)
        q2 += h6 * (p12 + 2.0 * (p22 + p32) + p42)
        q3 += h6 * (p13 + 2.0 * (p23 + p33) + p43)
        vx += h6 * (a1x + 2.0 * (a2x + a3x) + a4x)
        vy += h6 * (a1y + 2.0 * (a2y + a3y) + a4y)
        w += h6 * (a1w + 2.0 * (a2w + a3w) + a4w)
    return x, y, th, vx, vy, w, q0, q1, q2, q3


@njit(cache=True)
def period(s, t0, t1, t2, t3, h, n, C):
    """One control period of the per-run loop: `rk4` from s with its first stage computed here."""
    return rk4(s, t0, t1, t2, t3, h, n, C, 0, start(s, C, 0))
