"""The compiled (numba, cache=True) substeps of plant.robot_plant.RobotPlant.advance: one control period of
the robot profile's physics (battery, drivers, stick test, RK4 of the slipping wheels, slip bookkeeping).

A transcription of the plain-Python integrator it replaced, with the same floating-point operations in the same
order, so every output bit is unchanged (tests/plant/robot_loop_digest.py hashes whole runs; the plain code
is in git history). numba calls the same libm as CPython for sin, cos and tanh and, without fastmath, LLVM
neither reorders nor fuses the arithmetic (as plant/batch_kernel.py). The plant's state travels in one float
array (layout S_*), its constants in another (C_*), so a period is one call with no Python objects made.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .motor import armature_current_c, motor_torque

SQRT2 = math.sqrt(2.0)
J1 = (-1.0, 1.0, 1.0, -1.0)
J2 = (-1.0, 1.0, -1.0, 1.0)

# ---- state layout ------------------------------------------------------------------------------------------
S_BODY, S_PSI, S_OM, S_STUCK, S_CUR, S_LIM = 0, 6, 10, 14, 18, 22      # 6, 4, 4, 4 (1.0 = stuck), 4, 4 (1.0)
S_SOC, S_IBATT, S_VBUS, S_ACCB, S_ACCW = 26, 27, 28, 29, 31            # scalars; acc body, acc world: 2 each
S_ENERGY, S_SLIPT, S_SLIPD, S_CLIM, S_DRVPK = 33, 34, 35, 36, 37
N_S = 38

# ---- constants layout --------------------------------------------------------------------------------------
(C_MT, C_ML, C_IZZ, C_SCHUR, C_L, C_R, C_IS, C_COM, C_AX, C_AY,    # BodyCoeffs (change with the parameters)
 C_MU, C_COG, C_IVS, C_VS, C_TC, C_TV, C_BAND, C_BRK,               # traction, wheel friction
 C_RES, C_KE, C_KT, C_ETA, C_VD0, C_RD, C_ILIM,                     # MotorConsts order (plant.motor)
 C_CELLS, C_RINT, C_CAP, C_GRAV) = range(29)
N_C = 29


def profile_constants(prof, gravity: float) -> tuple:
    """The constants after the body's (C_MU on) of a RobotProfile: fixed for a run (ivs as RobotPlant had it)."""
    tr, wf, m, drv, bat = prof.traction, prof.wheel_friction, prof.motor, prof.driver, prof.battery
    return (tr.mu, tr.cog_height_m, 1.0 / (SQRT2 * tr.slip_speed_mps), tr.slip_speed_mps,
            wf.coulomb_nm, wf.viscous_nms, wf.stick_band_rads, wf.breakaway_nm,
            m.resistance, m.ke, m.kt, m.gear_efficiency, drv.v_drop_0, drv.r_drop, drv.current_limit_a,
            float(bat.cells), bat.internal_resistance_ohm, bat.capacity_ah, gravity)


def torque_source_constants(fixed: tuple) -> tuple:
    """profile_constants for a torque source (plant.robot_ideal's `motor` switch): R 1, Ke 0, Kt 1, eta 1, no drop,
    no current limit, one 1 V cell of no resistance (with an all-ones table), so motor_torque(d, ...) = d N m."""
    out = list(fixed)
    base = C_MU                                   # fixed holds the constants from C_MU on
    for i, v in ((C_RES, 1.0), (C_KE, 0.0), (C_KT, 1.0), (C_ETA, 1.0), (C_VD0, 0.0), (C_RD, 0.0),
                 (C_ILIM, math.inf), (C_CELLS, 1.0), (C_RINT, 0.0)):
        out[i - base] = v
    return tuple(out)


def constants(k, fixed: tuple) -> np.ndarray:
    """The constants array of a BodyCoeffs k (they change with the true parameters) and profile_constants."""
    return np.array((k.Mt, k.ml, k.Izz, k.schur, k.L, k.r, k.Is, k.com, k.ax, k.ay) + fixed, dtype=np.float64)


@njit(cache=True)
def _mc(C):
    """The MotorConsts tuple (plant.motor) from the constants array."""
    return (C[C_RES], C[C_KE], C[C_KT], C[C_ETA], C[C_VD0], C[C_RD], C[C_ILIM])


@njit(cache=True)
def bus_voltage(soc, i_battery, C, xs, ys):
    """plant.motor.bus_voltage: the table's open-circuit voltage (bisect_right) minus the internal drop."""
    s = 0.0 if soc < 0.0 else 1.0 if soc > 1.0 else soc
    j = 0
    while j < len(xs) and xs[j] <= s:
        j += 1
    if j <= 0:
        ocv = C[C_CELLS] * ys[0]
    elif j >= len(xs):
        ocv = C[C_CELLS] * ys[len(ys) - 1]
    else:
        x0, x1, y0, y1 = xs[j - 1], xs[j], ys[j - 1], ys[j]
        ocv = C[C_CELLS] * (y0 + (y1 - y0) * (s - x0) / (x1 - x0))
    return ocv - C[C_RINT] * i_battery


@njit(cache=True)
def normal_loads(C, abx, aby):
    """RobotPlant.normal_loads for the last body-frame acceleration (abx, aby)."""
    h = C[C_COG]
    W = C[C_MT] * C[C_GRAV]
    mx = W * C[C_COM] - C[C_MT] * abx * h
    my = W * C[C_COM] - C[C_MT] * aby * h
    # wheels at (+-a, +-b): N_i = W/4 + mx x_i / (4 a^2) + my y_i / (4 b^2) (the least-squares split of a rigid plate)
    qx, qy = 1.0 / (4.0 * C[C_AX]), 1.0 / (4.0 * C[C_AY])
    base = 0.25 * W
    px, py = qx * mx, qy * my
    n0, n1, n2, n3 = base + (px + py), base + (px - py), base + (-px + py), base + (-px - py)
    return (n0 if n0 > 0.0 else 0.0, n1 if n1 > 0.0 else 0.0, n2 if n2 > 0.0 else 0.0, n3 if n3 > 0.0 else 0.0)


@njit(cache=True)
def _solve(C, th, f0, f1, f2):
    """BodyCoeffs.solve."""
    s, c = math.sin(th), math.cos(th)
    ml, Mt = C[C_ML], C[C_MT]
    ga, gb = -ml * (s + c), ml * (c - s)
    aw = (f2 - (ga * f0 + gb * f1) / Mt) / C[C_SCHUR]
    return (f0 - ga * aw) / Mt, (f1 - gb * aw) / Mt, aw


@njit(cache=True)
def _deriv(C, mc, th, vx, vy, w, om, duty, vbus, fmax, stuck, dom, f):
    """(x'', y'', theta'') of one RK4 stage; psi'' into dom, the contact forces (tau units) into f."""
    tc, tv = C[C_TC], C[C_TV]
    c, s = math.cos(th), math.sin(th)
    b0 = c * vx + s * vy
    b1 = c * vy - s * vx
    Lw = C[C_L] * w
    r = C[C_R]
    Is = C[C_IS]
    ivs = C[C_IVS]
    for i in range(4):
        g = b0 + J1[i] * b1 + J2[i] * Lw
        fi = fmax[i] * math.tanh((r * om[i] - g) * ivs)
        f[i] = fi
        dom[i] = 0.0
        if not stuck[i]:
            oi = om[i]
            tm = motor_torque(duty[i], oi, vbus, mc)
            if oi > 0.0:
                tf = tc + tv * oi
            elif oi < 0.0:
                tf = -tc + tv * oi
            else:
                net = tm - r * fi
                tf = math.copysign(tc, net) if net != 0.0 else 0.0
            dom[i] = (tm - tf - r * fi) / Is
    fa = f[0] + f[1] + f[2] + f[3]
    fb = -f[0] + f[1] + f[2] - f[3]
    ww = C[C_ML] * w * w
    f0 = c * fa - s * fb + ww * (c - s)
    f1 = s * fa + c * fb + ww * (s + c)
    f2 = C[C_L] * (-f[0] + f[1] - f[2] + f[3])
    return _solve(C, th, f0, f1, f2)


@njit(cache=True)
def _stick_test(S, C, mc, duty, vbus, fmax, prev_om):
    """Karnopp: a wheel at (or through) zero speed holds while |T_motor - r f| <= break-away torque."""
    th, vx, vy, w = S[S_BODY + 2], S[S_BODY + 3], S[S_BODY + 4], S[S_BODY + 5]
    c, s = math.cos(th), math.sin(th)
    b0 = c * vx + s * vy
    b1 = c * vy - s * vx
    ivs = C[C_IVS]
    for i in range(4):
        oi = S[S_OM + i]
        stuck = S[S_STUCK + i] != 0.0
        near = abs(oi) < C[C_BAND] or (oi * prev_om[i] < 0.0)
        if not (stuck or near):
            continue
        g = b0 + J1[i] * b1 + J2[i] * C[C_L] * w
        fi = fmax[i] * math.tanh(-g * ivs)
        net = motor_torque(duty[i], 0.0, vbus, mc) - C[C_R] * fi
        if abs(net) <= C[C_BRK]:
            S[S_STUCK + i] = 1.0
            S[S_OM + i] = 0.0
        else:
            S[S_STUCK + i] = 0.0


@njit(cache=True)
def _rk4(S, C, mc, h, duty, vbus, fmax, stuck, om0, om2, om3, om4, k1, k2, k3, k4, f):
    """One RK4 substep of the body and the wheels (RobotPlant._rk4), then the slip bookkeeping."""
    x, y, th, vx, vy, w = S[0], S[1], S[2], S[3], S[4], S[5]
    for i in range(4):
        om0[i] = S[S_OM + i]
    hh = 0.5 * h
    a1x, a1y, a1w = _deriv(C, mc, th, vx, vy, w, om0, duty, vbus, fmax, stuck, k1, f)
    v20, v21, v22 = vx + hh * a1x, vy + hh * a1y, w + hh * a1w
    for i in range(4):
        om2[i] = om0[i] + hh * k1[i]
    a2x, a2y, a2w = _deriv(C, mc, th + hh * w, v20, v21, v22, om2, duty, vbus, fmax, stuck, k2, f)
    v30, v31, v32 = vx + hh * a2x, vy + hh * a2y, w + hh * a2w
    for i in range(4):
        om3[i] = om0[i] + hh * k2[i]
    a3x, a3y, a3w = _deriv(C, mc, th + hh * v22, v30, v31, v32, om3, duty, vbus, fmax, stuck, k3, f)
    v40, v41, v42 = vx + h * a3x, vy + h * a3y, w + h * a3w
    for i in range(4):
        om4[i] = om0[i] + h * k3[i]
    a4x, a4y, a4w = _deriv(C, mc, th + h * v32, v40, v41, v42, om4, duty, vbus, fmax, stuck, k4, f)
    h6 = h / 6.0
    nx = x + h6 * (vx + 2.0 * (v20 + v30) + v40)
    ny = y + h6 * (vy + 2.0 * (v21 + v31) + v41)
    nth = th + h6 * (w + 2.0 * (v22 + v32) + v42)
    nvx = vx + h6 * (a1x + 2.0 * (a2x + a3x) + a4x)
    nvy = vy + h6 * (a1y + 2.0 * (a2y + a3y) + a4y)
    nw = w + h6 * (a1w + 2.0 * (a2w + a3w) + a4w)
    for i in range(4):
        S[S_PSI + i] = S[S_PSI + i] + h6 * (om0[i] + 2.0 * (om2[i] + om3[i]) + om4[i])
        S[S_OM + i] = 0.0 if stuck[i] else om0[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    ax, ay = (nvx - vx) / h, (nvy - vy) / h
    c, s = math.cos(nth), math.sin(nth)
    S[S_ACCW], S[S_ACCW + 1] = ax, ay
    S[S_ACCB], S[S_ACCB + 1] = c * ax + s * ay, -s * ax + c * ay
    S[0], S[1], S[2], S[3], S[4], S[5] = nx, ny, nth, nvx, nvy, nw
    b0 = c * nvx + s * nvy
    b1 = c * nvy - s * nvx
    tot, any_slip = 0.0, False
    for i in range(4):
        v = abs(C[C_R] * S[S_OM + i] - (b0 + J1[i] * b1 + J2[i] * C[C_L] * nw)) / SQRT2
        tot += v
        any_slip = any_slip or v > C[C_VS]
    S[S_SLIPD] += 0.25 * tot * h
    if any_slip:
        S[S_SLIPT] += h


@njit(cache=True)
def advance(S, C, xs, ys, d0, d1, d2, d3, n, h):
    """n substeps of h (s) with the duties d0..d3 held: RobotPlant.advance on the state array S."""
    mc = _mc(C)
    duty = np.array((d0, d1, d2, d3))
    fmax = np.empty(4)
    prev_om = np.empty(4)
    stuck = np.empty(4, dtype=np.bool_)
    work = np.empty((9, 4))
    lim, res, ke, vd0, rd = C[C_ILIM], C[C_RES], C[C_KE], C[C_VD0], C[C_RD]
    for _ in range(n):
        vbus = bus_voltage(S[S_SOC], S[S_IBATT], C, xs, ys)
        S[S_VBUS] = vbus
        nl = normal_loads(C, S[S_ACCB], S[S_ACCB + 1])
        for i in range(4):
            fmax[i] = C[C_MU] * nl[i] / SQRT2
            prev_om[i] = S[S_OM + i]
        _stick_test(S, C, mc, duty, vbus, fmax, prev_om)
        for i in range(4):
            stuck[i] = S[S_STUCK + i] != 0.0
        # electrical side at the substep start (plant.motor.motor_point's current, effective duty and driver loss)
        ib, lim_any = 0.0, False
        p_a, p_b = 0.0, 0.0
        for i in range(4):
            d, om = duty[i], S[S_OM + i]
            cur = armature_current_c(d, om, vbus, mc)
            d_eff, limited = d, False
            if abs(cur) > lim:
                cur = math.copysign(lim, cur)
                sg = 1.0 if cur > 0.0 else -1.0
                u = cur * res + ke * om
                drop = vd0 * sg + rd * cur
                d_eff = u / (vbus - drop) if u >= 0.0 else u / (vbus + drop)
                limited = True
            p_drv = abs(d_eff) * (vd0 * abs(cur) + rd * cur * cur)
            if i < 2:
                p_a += p_drv
            else:
                p_b += p_drv
            S[S_CUR + i] = cur
            S[S_LIM + i] = 1.0 if limited else 0.0
            lim_any = lim_any or limited
            ib += d_eff * cur
        S[S_IBATT] = ib
        pk = S[S_DRVPK]
        if p_a > pk:
            pk = p_a
        if p_b > pk:
            pk = p_b
        S[S_DRVPK] = pk
        S[S_ENERGY] += vbus * ib * h
        S[S_SOC] -= ib * h / (3600.0 * C[C_CAP])
        if lim_any:
            S[S_CLIM] += h
        _rk4(S, C, mc, h, duty, vbus, fmax, stuck, work[0], work[1], work[2], work[3], work[4], work[5], work[6],
             work[7], work[8])
