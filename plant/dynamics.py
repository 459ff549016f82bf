"""Equations of motion of the mecanum robot (paper eq. 1 as read in docs/model.md).

G(p) p'' + K(p, p') p' + X^T F f = X^T tau, with tau = wheel torques / r (N).
The numpy functions (G, K, X, Omega, G0) are for clarity and tests; the hot path (`derivs`, the RK4 period)
is compiled, in one place: plant.paper_kernel; `derivs`, `accel` and `rk4_period` here call it.
Friction sign is smoothed: sgn(psi') ~ tanh(psi' / fric_eps) (fric_eps in rad/s),
so the right-hand side is smooth and a fixed-step RK4 can integrate it; true stiction
(holding at zero speed) is not modelled.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from . import paper_kernel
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


def coeff_array(k: PlantCoeffs) -> np.ndarray:
    """The 8 hot-path constants as the float array plant.paper_kernel takes (C, c0 = 0)."""
    return np.array(k, dtype=np.float64)


def derivs(th: float, vx: float, vy: float, w: float,
           t0: float, t1: float, t2: float, t3: float, k: PlantCoeffs):
    """(x'', y'', theta'', psi'_0..3) for heading th, velocity (vx, vy, w), wheel taus t0..t3 (N):
    plant.paper_kernel.derivs, the one compiled source."""
    return paper_kernel.derivs(float(th), float(vx), float(vy), float(w), float(t0), float(t1), float(t2), float(t3),
                               coeff_array(k), 0)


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


def rk4_period(s: Sequence[float], tau: Sequence[float], k: PlantCoeffs, h: float, n: int) -> tuple:
    """n classical RK4 steps of size h on the state s = (x, y, th, vx, vy, w, psi0..3) with taus (N) held:
    plant.paper_kernel.period, the one compiled source (plant.world calls it with its own arrays)."""
    t0, t1, t2, t3 = (float(v) for v in tau)
    return paper_kernel.period(tuple(float(v) for v in s), t0, t1, t2, t3, float(h), int(n), coeff_array(k))
