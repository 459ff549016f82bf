"""Equations of motion of the mecanum robot (paper eq. 1 as read in docs/model.md).

G(p) p'' + K(p, p') p' + X^T F f = X^T tau, with tau = wheel torques / r (N).
The numpy functions (G, K, X, Omega, G0) are for clarity and tests; `accel` and
`plant_coeffs` + `derivs` are the plain-float hot path used by the integrator.
Friction sign is smoothed: sgn(psi') ~ tanh(psi' / fric_eps) (fric_eps in rad/s),
so the right-hand side is smooth and a fixed-step RK4 can integrate it; true stiction
(holding at zero speed) is not modelled.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from .params import RobotParams

# Mecanum rows (wheel order FL, FR, RL, RR) without the lever arm: J_i = [1, J1[i], J2[i] * L].
J1 = (-1.0, 1.0, 1.0, -1.0)
J2 = (-1.0, 1.0, -1.0, 1.0)


def mecanum_J(L: float) -> np.ndarray:
    """4x3 mecanum matrix J (rows FL, FR, RL, RR)."""
    return np.array([[1.0, J1[i], J2[i] * L] for i in range(4)])


def rot(theta: float) -> np.ndarray:
    """Planar rotation R(theta) (body to world) embedded in 3x3 (theta row is identity)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def G(p: Sequence[float], params: RobotParams) -> np.ndarray:
    """Inertia matrix G(p) (3x3, symmetric positive definite)."""
    s, c = math.sin(p[2]), math.cos(p[2])
    mp, ml = params.m_p, params.m_p * params.l
    Mt = params.M0 + mp
    Izz = 2.0 * mp * params.l ** 2 + params.I_p + params.J0
    return np.array([[Mt, 0.0, -ml * (s + c)],
                     [0.0, Mt, ml * (c - s)],
                     [-ml * (s + c), ml * (c - s), Izz]])


def K(p: Sequence[float], pdot: Sequence[float], params: RobotParams) -> np.ndarray:
    """Coriolis/centripetal matrix K(p, p') with K p' the Lagrangian's velocity terms."""
    s, c = math.sin(p[2]), math.cos(p[2])
    ml, w = params.m_p * params.l, pdot[2]
    return np.array([[0.0, 0.0, -ml * w * (c - s)],
                     [0.0, 0.0, -ml * w * (s + c)],
                     [0.0, 0.0, 0.0]])


def G0(params) -> np.ndarray:
    """Known (wheel) part of G: diag(M0, M0, J0); works with RobotParams or ControllerParams."""
    return np.diag([params.M0, params.M0, params.J0])


def X(theta: float, L: float) -> np.ndarray:
    """Input matrix X = J R(theta)^T (4x3): wheel rates are (1/r) X p'."""
    return mecanum_J(L) @ rot(theta).T


def wheel_rates(p: Sequence[float], pdot: Sequence[float], r: float, L: float) -> tuple[float, float, float, float]:
    """Wheel angular rates psi' = (1/r) J R(theta)^T p' (rad/s, FL FR RL RR)."""
    c, s = math.cos(p[2]), math.sin(p[2])
    b0 = c * pdot[0] + s * pdot[1]
    b1 = -s * pdot[0] + c * pdot[1]
    w = pdot[2]
    return tuple((b0 + J1[i] * b1 + J2[i] * L * w) / r for i in range(4))  # type: ignore[return-value]


def friction(psi_dot: Sequence[float], fric: float, eps: float) -> tuple[float, float, float, float]:
    """Smoothed Coulomb friction F f per wheel (tau units, N): fric * tanh(psi'_i / eps)."""
    return tuple(fric * math.tanh(w / eps) for w in psi_dot)  # type: ignore[return-value]


def omega(p: Sequence[float], v: Sequence[float], v_ref: Sequence[float], a_ref: Sequence[float]) -> np.ndarray:
    """Regressor Omega with G(p) a + K(p, v) v_ref = G0 a + Omega Lambda, Lambda = [m_p, m_p l, I_p + 2 m_p l^2]."""
    sn, cs = math.sin(p[2]), math.cos(p[2])
    w, a = v[2], a_ref
    return np.array([[a[0], -(sn + cs) * a[2] - w * (cs - sn) * v_ref[2], 0.0],
                     [a[1], (cs - sn) * a[2] - w * (sn + cs) * v_ref[2], 0.0],
                     [0.0, -(sn + cs) * a[0] + (cs - sn) * a[1], a[2]]])


def kinetic_energy(p: Sequence[float], pdot: Sequence[float], params: RobotParams) -> float:
    """0.5 p'^T G(p) p' (J)."""
    v = np.asarray(pdot, dtype=float)
    return 0.5 * float(v @ G(p, params) @ v)


class PlantCoeffs(NamedTuple):
    """Constant floats of the hot path, computed once per parameter set."""

    Mt: float      # M0 + m_p
    ml: float      # m_p l
    Izz: float     # 2 m_p l^2 + I_p + J0
    schur: float   # Izz - 2 (m_p l)^2 / Mt: the theta pivot of the closed-form solve of G
    L: float
    r: float
    fric: float
    fric_eps: float


def plant_coeffs(params: RobotParams) -> PlantCoeffs:
    """Precompute the hot-path constants of a RobotParams."""
    Mt = params.M0 + params.m_p
    ml = params.m_p * params.l
    Izz = 2.0 * params.m_p * params.l ** 2 + params.I_p + params.J0
    return PlantCoeffs(Mt, ml, Izz, Izz - 2.0 * ml * ml / Mt, params.lever, params.r, params.fric, params.fric_eps)


def derivs(th: float, vx: float, vy: float, w: float,
           t0: float, t1: float, t2: float, t3: float, k: PlantCoeffs):
    """Hot path: (x'', y'', theta'', psi'_0..3) for heading th, velocity (vx, vy, w), wheel taus t0..t3 (N)."""
    Mt, ml, Izz, schur, L, r, fric, eps = k
    c = math.cos(th)
    s = math.sin(th)
    b0 = c * vx + s * vy
    b1 = c * vy - s * vx
    Lw = L * w
    ir = 1.0 / r
    w0 = (b0 - b1 - Lw) * ir
    w1 = (b0 + b1 + Lw) * ir
    w2 = (b0 + b1 - Lw) * ir
    w3 = (b0 - b1 + Lw) * ir
    tanh = math.tanh
    if fric > 0.0:
        ie = 1.0 / eps
        u0 = t0 - fric * tanh(w0 * ie)
        u1 = t1 - fric * tanh(w1 * ie)
        u2 = t2 - fric * tanh(w2 * ie)
        u3 = t3 - fric * tanh(w3 * ie)
    else:
        u0, u1, u2, u3 = t0, t1, t2, t3
    # generalized force X^T u = R J^T u, minus K p'
    fa = u0 + u1 + u2 + u3
    fb = -u0 + u1 + u2 - u3
    ww = ml * w * w
    spc = s + c
    cms = c - s
    f0 = c * fa - s * fb + ww * cms
    f1 = s * fa + c * fb + ww * spc
    f2 = L * (-u0 + u1 - u2 + u3)
    # closed-form solve of G a = f, G = [[Mt,0,ga],[0,Mt,gb],[ga,gb,Izz]], ga^2+gb^2 = 2 ml^2
    ga = -ml * spc
    gb = ml * cms
    aw = (f2 - (ga * f0 + gb * f1) / Mt) / schur
    ax = (f0 - ga * aw) / Mt
    ay = (f1 - gb * aw) / Mt
    return ax, ay, aw, w0, w1, w2, w3


def accel(p: Sequence[float], pdot: Sequence[float], tau: Sequence[float], params: RobotParams) -> tuple[float, float, float]:
    """Solve G p'' = X^T (tau - F f) - K p' for p'' (tau = wheel torques / r, N; friction smoothed)."""
    out = derivs(p[2], pdot[0], pdot[1], pdot[2], tau[0], tau[1], tau[2], tau[3], plant_coeffs(params))
    return out[0], out[1], out[2]


def accel_numpy(p: Sequence[float], pdot: Sequence[float], tau: Sequence[float], params: RobotParams) -> np.ndarray:
    """numpy version of `accel` (linear solve), for tests."""
    psi = wheel_rates(p, pdot, params.r, params.lever)
    ff = np.array(friction(psi, params.fric, params.fric_eps))
    rhs = X(p[2], params.lever).T @ (np.asarray(tau, float) - ff) - K(p, pdot, params) @ np.asarray(pdot, float)
    return np.linalg.solve(G(p, params), rhs)


def rk4_period_reference(s: Sequence[float], tau: Sequence[float], k: PlantCoeffs, h: float, n: int) -> tuple:
    """n classical RK4 steps of size h on the state s = (x, y, th, vx, vy, w, psi0..3) with taus (N) held;
    written with `derivs` calls. The readable reference of `rk4_period` (which must equal it bit for bit)."""
    t0, t1, t2, t3 = tau
    x, y, th, vx, vy, w, q0, q1, q2, q3 = s
    hh, h6 = 0.5 * h, h / 6.0
    for _ in range(n):
        a1x, a1y, a1w, p10, p11, p12, p13 = derivs(th, vx, vy, w, t0, t1, t2, t3, k)
        v2x, v2y, v2w = vx + hh * a1x, vy + hh * a1y, w + hh * a1w
        a2x, a2y, a2w, p20, p21, p22, p23 = derivs(th + hh * w, v2x, v2y, v2w, t0, t1, t2, t3, k)
        v3x, v3y, v3w = vx + hh * a2x, vy + hh * a2y, w + hh * a2w
        a3x, a3y, a3w, p30, p31, p32, p33 = derivs(th + hh * v2w, v3x, v3y, v3w, t0, t1, t2, t3, k)
        v4x, v4y, v4w = vx + h * a3x, vy + h * a3y, w + h * a3w
        a4x, a4y, a4w, p40, p41, p42, p43 = derivs(th + h * v3w, v4x, v4y, v4w, t0, t1, t2, t3, k)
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
    return (x, y, th, vx, vy, w, q0, q1, q2, q3)


def rk4_period(s: Sequence[float], tau: Sequence[float], k: PlantCoeffs, h: float, n: int) -> tuple:
    """Hot path: `rk4_period_reference` with `derivs` inlined in each of the four stages (no calls, no
    tuples), the same floating-point operations in the same order, so the result is identical bit for bit."""
    if not k.fric > 0.0:
        return rk4_period_reference(s, tau, k, h, n)
    t0, t1, t2, t3 = tau
    Mt, ml, _Izz, schur, L, r, fric, eps = k
    ir = 1.0 / r
    ie = 1.0 / eps
    nml = -ml
    cos, sin, tanh = math.cos, math.sin, math.tanh
    x, y, th, vx, vy, w, q0, q1, q2, q3 = s
    hh, h6 = 0.5 * h, h / 6.0
    for _ in range(n):
        # stage 1 at (th, vx, vy, w)
        c = cos(th)
        sn = sin(th)
        b0 = c * vx + sn * vy
        b1 = c * vy - sn * vx
        Lw = L * w
        d, e = b0 - b1, b0 + b1
        p10 = (d - Lw) * ir
        p11 = (e + Lw) * ir
        p12 = (e - Lw) * ir
        p13 = (d + Lw) * ir
        u0 = t0 - fric * tanh(p10 * ie)
        u1 = t1 - fric * tanh(p11 * ie)
        u2 = t2 - fric * tanh(p12 * ie)
        u3 = t3 - fric * tanh(p13 * ie)
        fa = u0 + u1 + u2 + u3
        m = -u0 + u1
        fb = m + u2 - u3
        ww = ml * w * w
        spc = sn + c
        cms = c - sn
        f0 = c * fa - sn * fb + ww * cms
        f1 = sn * fa + c * fb + ww * spc
        ga = nml * spc
        gb = ml * cms
        a1w = (L * (m - u2 + u3) - (ga * f0 + gb * f1) / Mt) / schur
        a1x = (f0 - ga * a1w) / Mt
        a1y = (f1 - gb * a1w) / Mt
        # stage 2
        v2x, v2y, v2w = vx + hh * a1x, vy + hh * a1y, w + hh * a1w
        tt = th + hh * w
        c = cos(tt)
        sn = sin(tt)
        b0 = c * v2x + sn * v2y
        b1 = c * v2y - sn * v2x
        Lw = L * v2w
        d, e = b0 - b1, b0 + b1
        p20 = (d - Lw) * ir
        p21 = (e + Lw) * ir
        p22 = (e - Lw) * ir
        p23 = (d + Lw) * ir
        u0 = t0 - fric * tanh(p20 * ie)
        u1 = t1 - fric * tanh(p21 * ie)
        u2 = t2 - fric * tanh(p22 * ie)
        u3 = t3 - fric * tanh(p23 * ie)
        fa = u0 + u1 + u2 + u3
        m = -u0 + u1
        fb = m + u2 - u3
        ww = ml * v2w * v2w
        spc = sn + c
        cms = c - sn
        f0 = c * fa - sn * fb + ww * cms
        f1 = sn * fa + c * fb + ww * spc
        ga = nml * spc
        gb = ml * cms
        a2w = (L * (m - u2 + u3) - (ga * f0 + gb * f1) / Mt) / schur
        a2x = (f0 - ga * a2w) / Mt
        a2y = (f1 - gb * a2w) / Mt
        # stage 3
        v3x, v3y, v3w = vx + hh * a2x, vy + hh * a2y, w + hh * a2w
        tt = th + hh * v2w
        c = cos(tt)
        sn = sin(tt)
        b0 = c * v3x + sn * v3y
        b1 = c * v3y - sn * v3x
        Lw = L * v3w
        d, e = b0 - b1, b0 + b1
        p30 = (d - Lw) * ir
        p31 = (e + Lw) * ir
        p32 = (e - Lw) * ir
        p33 = (d + Lw) * ir
        u0 = t0 - fric * tanh(p30 * ie)
        u1 = t1 - fric * tanh(p31 * ie)
        u2 = t2 - fric * tanh(p32 * ie)
        u3 = t3 - fric * tanh(p33 * ie)
        fa = u0 + u1 + u2 + u3
        m = -u0 + u1
        fb = m + u2 - u3
        ww = ml * v3w * v3w
        spc = sn + c
        cms = c - sn
        f0 = c * fa - sn * fb + ww * cms
        f1 = sn * fa + c * fb + ww * spc
        ga = nml * spc
        gb = ml * cms
        a3w = (L * (m - u2 + u3) - (ga * f0 + gb * f1) / Mt) / schur
        a3x = (f0 - ga * a3w) / Mt
        a3y = (f1 - gb * a3w) / Mt
        # stage 4
        v4x, v4y, v4w = vx + h * a3x, vy + h * a3y, w + h * a3w
        tt = th + h * v3w
        c = cos(tt)
        sn = sin(tt)
        b0 = c * v4x + sn * v4y
        b1 = c * v4y - sn * v4x
        Lw = L * v4w
        d, e = b0 - b1, b0 + b1
        p40 = (d - Lw) * ir
        p41 = (e + Lw) * ir
        p42 = (e - Lw) * ir
        p43 = (d + Lw) * ir
        u0 = t0 - fric * tanh(p40 * ie)
        u1 = t1 - fric * tanh(p41 * ie)
        u2 = t2 - fric * tanh(p42 * ie)
        u3 = t3 - fric * tanh(p43 * ie)
        fa = u0 + u1 + u2 + u3
        m = -u0 + u1
        fb = m + u2 - u3
        ww = ml * v4w * v4w
        spc = sn + c
        cms = c - sn
        f0 = c * fa - sn * fb + ww * cms
        f1 = sn * fa + c * fb + ww * spc
        ga = nml * spc
        gb = ml * cms
        a4w = (L * (m - u2 + u3) - (ga * f0 + gb * f1) / Mt) / schur
        a4x = (f0 - ga * a4w) / Mt
        a4y = (f1 - gb * a4w) / Mt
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
    return (x, y, th, vx, vy, w, q0, q1, q2, q3)
