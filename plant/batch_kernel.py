"""The compiled (numba, cache=True) inner loop of plant.batch: many closed-loop runs advanced over a batch axis.

Each function transcribes one piece of the plain-Python loop (plant.world.World with plant.reference.Pipeline;
the arena's rangers, guard and contacts are in plant.batch_arena; the plant's dynamics are plant.paper_kernel's,
the compiled functions World calls too) with the same floating-point operations in the same order, so every
run's result is bit-identical to plant.sim.run_closed_loop (tests/plant/test_batch.py checks it). numba calls the same libm as CPython for sin,
cos, tanh, fmod and pow; no fastmath, so LLVM neither reorders nor fuses the arithmetic. Where Python computes
x ** 2 (libm pow, which is not always x * x), the kernel calls pow with an exponent read at run time so LLVM
cannot fold it into a multiply. Long on purpose (one closed-loop step in one place): splitting
it further would only scatter the one-to-one correspondence with the Python code it mirrors.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .paper_kernel import accel, rk4, wheels
from .batch_arena import N_P_ARENA, N_S_ARENA, P_ARENA, count_contact, guard, ranges_stale, remainder, set_ranges
from .reference.pipeline import STATUS_ACTIVE, STATUS_BOUNDARY, STATUS_RANGES_STALE, STATUS_SATURATED

_PI = math.pi
_NEG_PI = -math.pi
_TWO_PI = 2.0 * math.pi
_RAD2DEG = 180.0 / math.pi       # CPython's math.degrees multiplies by this constant

# ---- column layout of the per-run parameter matrix P (floats) ------------------------------------------
(P_VAR, P_TLIM, P_STEP_T, P_NM, P_NL, P_NI, P_U, P_PER0, P_PER1, P_PER2, P_PH0, P_PH1, P_PH2, P_M0, P_J0,
 P_TWO, P_NOISE, P_ALPHA, P_AB0, P_AB1, P_AB2, P_GB, P_SA, P_GSIG, P_HN, P_KACC, P_GLSB, P_RADLSB, P_KENC,
 P_GRAV, P_MODE, P_K, P_CM0, P_CJ0, P_KB, P_G1, P_G2, P_G3, P_L00, P_L01, P_L02, P_LEV, P_RW, P_R32, P_KE,
 P_FRIC, P_DB, P_TMAX, P_HRAD, P_GLSBC, P_CB, P_CA) = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28,
    29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 58)
N_P = N_P_ARENA          # P_CB..P_CB+7: coefficients before a payload step, P_CA..P_CA+7: after; then arena
VAR_FIXED, VAR_SIN, VAR_STEP = 0, 1, 2

# ---- column layout of the per-run state matrix S (floats) ----------------------------------------------
S_X, S_T, S_F, S_HASF, S_EP, S_EV, S_FIRST, S_LAM, S_SE2, S_MAXE, S_STH2, S_EN, S_NERR, S_C, S_ECOS, S_ESIN = (
    0, 10, 14, 18, 19, 22, 25, 26, 29, 30, 31, 32, 33, 34, 42, 43)
N_S = N_S_ARENA          # S_C..S_C+7: the plant coefficients in force (Mt, ml, Izz, schur, L, r, fric, eps);
                         # S_ECOS, S_ESIN: cos and sin of the estimator's heading after its last update

# ---- columns of the per-step record R[i, k] (what plant.sim.run_closed_loop records of step k) ------------
R_POSE, R_EST, R_TORQUE, R_LAM, R_BITS = 0, 3, 6, 10, 13      # true pose before the period, estimate after
N_R = 14                                                        # the step, the pipeline's torques, lambda_hat


@njit(cache=True)
def rk4_period(S, i, t0, t1, t2, t3, h, n, first):
    """plant.paper_kernel.rk4 on run i's state S[i, 0:10] (in place), coefficients S[i, S_C:];
    first = (cos th, sin th, the four wheel rates and frictions) at the state the period starts from."""
    s = (S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 5], S[i, 6], S[i, 7], S[i, 8], S[i, 9])
    x, y, th, vx, vy, w, q0, q1, q2, q3 = rk4(s, t0, t1, t2, t3, h, n, S[i], S_C, first)
    S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 5] = x, y, th, vx, vy, w
    S[i, 6], S[i, 7], S[i, 8], S[i, 9] = q0, q1, q2, q3


@njit(cache=True)
def _set_coeffs_sin(P, S, i, t):
    """plant.uncertainty.true_params (variation sin) then plant.dynamics.plant_coeffs, into S[i, S_C:]."""
    u = P[i, P_U]
    f0 = 1.0 + u * math.sin(_TWO_PI * t / P[i, P_PER0] + P[i, P_PH0])
    f1 = 1.0 + u * math.sin(_TWO_PI * t / P[i, P_PER1] + P[i, P_PH1])
    f2 = 1.0 + u * math.sin(_TWO_PI * t / P[i, P_PER2] + P[i, P_PH2])
    m_p = P[i, P_NM] * f0
    l = P[i, P_NL] * f1
    I_p = P[i, P_NI] * f2
    Mt = P[i, P_M0] + m_p
    ml = m_p * l
    Izz = 2.0 * m_p * math.pow(l, P[i, P_TWO]) + I_p + P[i, P_J0]
    S[i, S_C] = Mt
    S[i, S_C + 1] = ml
    S[i, S_C + 2] = Izz
    S[i, S_C + 3] = Izz - 2.0 * ml * ml / Mt


@njit(cache=True)
def _imu(P, S, i, e, axw, ayw, theta, cs, sn, omega):
    """plant.sensors.SensorSuite.imu for run i with its five normals e, cs, sn = cos, sin of theta:
    (n0, n1, n2, gyro, heading) ints."""
    r0, r1, r2, r3 = cs * axw + sn * ayw, -sn * axw + cs * ayw, P[i, P_GRAV], omega
    a = P[i, P_ALPHA]
    if S[i, S_HASF] != 0.0 and a != 1.0:
        f0, f1, f2, f3 = S[i, S_F], S[i, S_F + 1], S[i, S_F + 2], S[i, S_F + 3]
        r0, r1, r2, r3 = f0 + a * (r0 - f0), f1 + a * (r1 - f1), f2 + a * (r2 - f2), f3 + a * (r3 - f3)
    S[i, S_F], S[i, S_F + 1], S[i, S_F + 2], S[i, S_F + 3] = r0, r1, r2, r3
    S[i, S_HASF] = 1.0
    heading = theta
    if P[i, P_NOISE] != 0.0:
        sa = P[i, P_SA]
        r0, r1, r2 = r0 + P[i, P_AB0] + sa * e[0], r1 + P[i, P_AB1] + sa * e[1], r2 + P[i, P_AB2] + sa * e[2]
        r3 = r3 + P[i, P_GB] + P[i, P_GSIG] * e[3]
        heading = theta + P[i, P_HN] * e[4]
    k_acc = P[i, P_KACC]
    n0 = _sat16(math.floor(r0 * k_acc + 0.5))
    n1 = _sat16(math.floor(r1 * k_acc + 0.5))
    n2 = _sat16(math.floor(r2 * k_acc + 0.5))
    n3 = _sat16(math.floor(r3 * _RAD2DEG * P[i, P_GLSB] + 0.5))
    n4 = ((np.int64(math.floor(heading / P[i, P_RADLSB] + 0.5)) + 32768) & 0xFFFF) - 32768
    return n0, n1, n2, n3, n4


@njit(cache=True)
def _sat16(v):
    """Saturate a whole float to int16's range (as an int)."""
    n = np.int64(v)
    return -32768 if n < -32768 else 32767 if n > 32767 else n


@njit(cache=True)
def _step(P, S, I, i, k, ref, time_us, dtk, noadapt, e, ping, er, dt, n_sub, R, rec):
    """One control step of run i: a ping's ranges, sensor frame, reference pipeline, World.advance, metrics;
    rec: the step's record into R[i, k] too."""
    C = S[i]
    if rec:
        R[i, k, R_POSE], R[i, k, R_POSE + 1], R[i, k, R_POSE + 2] = S[i, 0], S[i, 1], S[i, 2]
    if ping:
        set_ranges(P, S, i, er, time_us[k])
    # ---- World.sensor_frame: the IMU from derivs with the torque held, encoders ----
    r = S[i, S_C + 5]
    th, w = S[i, 2], S[i, 5]
    cth, sth = math.cos(th), math.sin(th)
    wr0, wr1, wr2, wr3, g0, g1, g2, g3 = wheels(cth, sth, S[i, 3], S[i, 4], w, C, S_C)
    first = (cth, sth, wr0, wr1, wr2, wr3, g0, g1, g2, g3)     # also the period's first RK4 stage (see wheels)
    ax, ay, _aw = accel(cth, sth, w, S[i, S_T] / r, S[i, S_T + 1] / r, S[i, S_T + 2] / r, S[i, S_T + 3] / r,
                        g0, g1, g2, g3, C, S_C)
    _n0, _n1, _n2, gyro_z, head = _imu(P, S, i, e, ax, ay, th, cth, sth, w)
    kenc = P[i, P_KENC]
    e0 = np.int64(math.floor(S[i, 6] * kenc))
    e1 = np.int64(math.floor(S[i, 7] * kenc))
    e2 = np.int64(math.floor(S[i, 8] * kenc))
    e3 = np.int64(math.floor(S[i, 9] * kenc))
    pr0, pr1, pr2 = ref[k, 0], ref[k, 1], ref[k, 2]
    vr0, vr1, vr2 = ref[k, 3], ref[k, 4], ref[k, 5]
    ar0, ar1, ar2 = ref[k, 6], ref[k, 7], ref[k, 8]
    # ---- estimator.update ----
    fdt = dtk[k]
    x, y, th_prev = S[i, S_EP], S[i, S_EP + 1], S[i, S_EP + 2]
    heading = head * P[i, P_HRAD]
    wp = remainder(th_prev, _TWO_PI)
    if wp == _NEG_PI:
        wp = _PI
    dh = remainder(heading - wp, _TWO_PI)
    if dh == _NEG_PI:
        dh = _PI
    th_e = th_prev + dh
    ce, se = math.cos(th_e), math.sin(th_e)      # the estimator's, then the controller's and the allocation's
    rebased = False
    if S[i, S_FIRST] != 0.0:
        S[i, S_FIRST] = 0.0
        S[i, S_EP + 2] = th_e
        S[i, S_EV], S[i, S_EV + 1], S[i, S_EV + 2] = 0.0, 0.0, 0.0
    else:
        rebased = noadapt[k]
        omega_gyro = gyro_z / P[i, P_GLSBC] * _PI / 180.0
        rw = P[i, P_R32]
        kk = P[i, P_KE] / fdt
        w0 = (e0 - I[i, 0]) * kk
        w1 = (e1 - I[i, 1]) * kk
        w2 = (e2 - I[i, 2]) * kk
        w3 = (e3 - I[i, 3]) * kk
        vb0 = rw * (w0 + w1 + w2 + w3) / 4.0
        vb1 = rw * (-w0 + w1 + w2 - w3) / 4.0
        cs = 0.5 * (S[i, S_ECOS] + ce)          # cos, sin of th_prev: this update's start, the last one's end
        sn = 0.5 * (S[i, S_ESIN] + se)
        v0, v1 = cs * vb0 - sn * vb1, sn * vb0 + cs * vb1
        S[i, S_EP], S[i, S_EP + 1], S[i, S_EP + 2] = x + v0 * fdt, y + v1 * fdt, th_e
        S[i, S_EV], S[i, S_EV + 1], S[i, S_EV + 2] = v0, v1, omega_gyro
    I[i, 0], I[i, 1], I[i, 2], I[i, 3] = e0, e1, e2, e3
    S[i, S_ECOS], S[i, S_ESIN] = ce, se
    # ---- controller.tau_bar ----
    p0, p1, p2 = S[i, S_EP], S[i, S_EP + 1], S[i, S_EP + 2]
    kp = P[i, P_K]
    pe0, pe1 = p0 - pr0, p1 - pr1
    pe2 = remainder(p2 - pr2, _TWO_PI)
    if pe2 == _NEG_PI:
        pe2 = _PI
    ve0, ve1, ve2 = S[i, S_EV] - vr0, S[i, S_EV + 1] - vr1, S[i, S_EV + 2] - vr2
    s0, s1, s2 = ve0 + kp * pe0, ve1 + kp * pe1, ve2 + kp * pe2
    vref2 = vr2 - kp * pe2
    a0, a1, a2 = ar0 - kp * ve0, ar1 - kp * ve1, ar2 - kp * ve2
    sn, cs = se, ce                              # sin, cos of p2 = th_e
    wv = S[i, S_EV + 2]
    spc, cms = sn + cs, cs - sn
    o01 = -spc * a2 - wv * cms * vref2
    o11 = cms * a2 - wv * spc * vref2
    o21 = -spc * a0 + cms * a1
    m0, j0, kb = P[i, P_CM0], P[i, P_CJ0], P[i, P_KB]
    l0, l1, l2 = S[i, S_LAM], S[i, S_LAM + 1], S[i, S_LAM + 2]
    tb0 = m0 * a0 + a0 * l0 + o01 * l1 - kb * s0
    tb1 = m0 * a1 + a1 * l0 + o11 * l1 - kb * s1
    tb2 = j0 * a2 + o21 * l1 + a2 * l2 - kb * s2
    if not rebased:
        if P[i, P_MODE] == 1.0:
            S[i, S_LAM] = l0 - fdt * (a0 * s0 + a1 * s1) / P[i, P_G1]
            S[i, S_LAM + 1] = l1 - fdt * (o01 * s0 + o11 * s1 + o21 * s2) / P[i, P_G2]
            S[i, S_LAM + 2] = l2 - fdt * (a2 * s2) / P[i, P_G3]
        else:
            S[i, S_LAM], S[i, S_LAM + 1], S[i, S_LAM + 2] = P[i, P_L00], P[i, P_L01], P[i, P_L02]
    # ---- guard (without an arena every ranger reads no echo: tau_bar passes unchanged); allocation ----
    boundary, stale = False, False
    if P[i, P_ARENA] != 0.0:
        tb0, tb1, boundary, stale = guard(P, S, i, tb0, tb1, time_us[k], ce, se)
    elif rec:
        stale = ranges_stale(P, S, i, time_us[k])
    L = P[i, P_LEV]
    t0, t1, t2 = tb0 / 4.0, tb1 / 4.0, tb2 / (4.0 * L * L)
    b0, b1 = cs * t0 + sn * t1, -sn * t0 + cs * t1
    Lt = L * t2
    ta0, ta1, ta2, ta3 = b0 - b1 - Lt, b0 + b1 + Lt, b0 + b1 - Lt, b0 - b1 + Lt
    rw = P[i, P_RW]
    b0, b1 = cs * vr0 + sn * vr1, -sn * vr0 + cs * vr1
    Lw = L * vr2
    f, db = P[i, P_FRIC], P[i, P_DB]
    wd0, wd1, wd2, wd3 = b0 - b1 - Lw, b0 + b1 + Lw, b0 + b1 - Lw, b0 - b1 + Lw
    fc0 = 0.0 if abs(wd0) < db else (f if wd0 > 0.0 else -f)
    fc1 = 0.0 if abs(wd1) < db else (f if wd1 > 0.0 else -f)
    fc2 = 0.0 if abs(wd2) < db else (f if wd2 > 0.0 else -f)
    fc3 = 0.0 if abs(wd3) < db else (f if wd3 > 0.0 else -f)
    lim = P[i, P_TMAX]
    u0, u1, u2, u3 = rw * (ta0 + fc0), rw * (ta1 + fc1), rw * (ta2 + fc2), rw * (ta3 + fc3)
    T0, T1, T2, T3 = _clip(u0, lim), _clip(u1, lim), _clip(u2, lim), _clip(u3, lim)
    if rec:
        sat = (u0 > lim or u0 < -lim or u1 > lim or u1 < -lim or u2 > lim or u2 < -lim or u3 > lim or u3 < -lim)
        status = STATUS_ACTIVE | (STATUS_BOUNDARY if boundary else 0) | (STATUS_RANGES_STALE if stale else 0) \
            | (STATUS_SATURATED if sat else 0)
        for j in range(3):
            R[i, k, R_EST + j] = S[i, S_EP + j]
            R[i, k, R_LAM + j] = S[i, S_LAM + j]
        R[i, k, R_TORQUE], R[i, k, R_TORQUE + 1], R[i, k, R_TORQUE + 2], R[i, k, R_TORQUE + 3] = T0, T1, T2, T3
        R[i, k, R_BITS] = status
    # ---- World.advance ----
    lim = P[i, P_TLIM]
    T0, T1, T2, T3 = _clip(T0, lim), _clip(T1, lim), _clip(T2, lim), _clip(T3, lim)
    S[i, S_T], S[i, S_T + 1], S[i, S_T + 2], S[i, S_T + 3] = T0, T1, T2, T3
    var = P[i, P_VAR]
    if var == VAR_SIN:
        _set_coeffs_sin(P, S, i, k * dt)
    elif var == VAR_STEP:
        src = P_CB if k * dt < P[i, P_STEP_T] else P_CA
        for j in range(8):
            S[i, S_C + j] = P[i, src + j]
    ir = 1.0 / S[i, S_C + 5]
    rk4_period(S, i, T0 * ir, T1 * ir, T2 * ir, T3 * ir, dt / n_sub, n_sub, first)
    S[i, S_EN] += (T0 * T0 + T1 * T1 + T2 * T2 + T3 * T3) * dt
    kn = k + 1
    ex, ey = S[i, 0] - ref[kn, 0], S[i, 1] - ref[kn, 1]
    e2 = ex * ex + ey * ey
    S[i, S_SE2] += e2
    if e2 > S[i, S_MAXE]:
        S[i, S_MAXE] = e2
    eth = remainder(S[i, 2] - ref[kn, 2], _TWO_PI)
    S[i, S_STH2] += eth * eth
    S[i, S_NERR] += 1.0
    count_contact(P, S, i)


@njit(cache=True)
def _clip(T, lim):
    """min(lim, max(-lim, T)) as World.advance writes it (allocation's clip gives the same for finite T)."""
    return min(lim, max(-lim, T))


@njit(cache=True, parallel=True)
def advance_chunk(P, S, I, noise, rnoise, k0, k1, ref, time_us, dtk, noadapt, pings, dt, n_sub, R):
    """Steps k0..k1-1 of every run (prange over runs); noise[i, k - k0] holds run i's IMU normals of step k,
    rnoise[i, k - k0] its ranger normals when pings[k] (a HIL_RANGES is due); R (runs x steps x N_R) gets
    each step's record, unless it has no steps (shape (runs, 0, N_R): metrics only)."""
    rec = R.shape[1] > 0
    for i in prange(S.shape[0]):
        _steps(P, S, I, i, noise, rnoise, k0, k1, ref, time_us, dtk, noadapt, pings, dt, n_sub, R, rec)


@njit(cache=True)
def advance_one(P, S, I, noise, rnoise, k0, k1, ref, time_us, dtk, noadapt, pings, dt, n_sub, R):
    """advance_chunk for a batch of one run, without the thread pool's start per call."""
    _steps(P, S, I, 0, noise, rnoise, k0, k1, ref, time_us, dtk, noadapt, pings, dt, n_sub, R, R.shape[1] > 0)


@njit(cache=True)
def _steps(P, S, I, i, noise, rnoise, k0, k1, ref, time_us, dtk, noadapt, pings, dt, n_sub, R, rec):
    """Steps k0..k1-1 of run i."""
    for k in range(k0, k1):
        _step(P, S, I, i, k, ref, time_us, dtk, noadapt, noise[i, k - k0], pings[k], rnoise[i, k - k0], dt, n_sub,
              R, rec)
