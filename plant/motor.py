"""Forward models of the robot profile's drive: DC gearmotor, H-bridge driver, PWM and battery (pure functions).

Averaged PWM model: the motor sees the mean bridge voltage d V_bus (continuous conduction, slow-decay
equivalent), minus the bridge's drop |d| (v_drop_0 + r_drop |I|) while it conducts; the electrical time
constant (L/R ~ 1 ms for this motor class) is below the 2 ms physics step and is neglected (quasi-static
current). The PWM ripple, discontinuous conduction at low duty and coast (fast-decay) modes are not
in this map; fast_decay_average computes the board's wired EN-PWM bridge with them (not yet in the loop). Everything is referred to the wheel shaft: Ke, Kt in V s/rad and N m/A at the output.
"""
from __future__ import annotations

import bisect
import math
from typing import NamedTuple

from numba import njit

from .profiles import BatteryParams, DriverParams, MotorParams


class MotorPoint(NamedTuple):
    """One operating point: current (A), effective duty (after the current limit), output torque (N m),
    whether the current limit acted, and the power terms (W) of the energy balance."""

    current: float
    duty_eff: float
    torque: float
    limited: bool
    p_battery: float     # d_eff V_bus I: what the bridge draws from the bus
    p_driver: float      # |d_eff| (v_drop_0 |I| + r_drop I^2)
    p_copper: float      # R I^2
    p_gear: float        # gearbox loss, >= 0
    p_mech: float        # torque * omega at the wheel


def quantize_duty(duty: float, steps: int = 255) -> float:
    """A duty in [-1, 1] as the board's analogWrite can give it: n / steps, n an integer in [-steps, steps]."""
    d = -1.0 if duty < -1.0 else 1.0 if duty > 1.0 else duty
    return math.floor(d * steps + 0.5) / steps


def armature_current(duty: float, omega: float, v_bus: float, m: MotorParams, drv: DriverParams) -> float:
    """Current (A) for a duty in [-1, 1] at wheel speed omega (rad/s), before the driver's current limit.

    Solves I (R + |d| r_drop) = d V_bus - |d| v_drop_0 sgn(I) - Ke omega; no current flows while the
    bridge's threshold drop exceeds the net voltage (the sign assumed and the sign found disagree).
    """
    return armature_current_c(duty, omega, v_bus, motor_consts(m, drv))


@njit(cache=True)
def armature_current_c(duty: float, omega: float, v_bus: float, mc) -> float:
    """armature_current with the constants of motor_consts (compiled: plant.robot_kernel's substeps call it)."""
    R, ke, _kt, _eta, vd0, rd, _lim = mc
    ad = abs(duty)
    den = R + ad * rd
    e = duty * v_bus - ke * omega
    i_pos = (e - ad * vd0) / den
    if i_pos > 0.0:
        return i_pos
    i_neg = (e + ad * vd0) / den
    return i_neg if i_neg < 0.0 else 0.0


def motor_point(duty: float, omega: float, v_bus: float, m: MotorParams, drv: DriverParams) -> MotorPoint:
    """The full operating point: current limit (the driver chops: a lower effective duty), gear losses
    (eta when driving, 1/eta when back-driven), and each power term of the balance."""
    i = armature_current(duty, omega, v_bus, m, drv)
    lim = drv.current_limit_a
    d_eff, limited = duty, False
    if abs(i) > lim:
        i = math.copysign(lim, i)
        s = 1.0 if i > 0.0 else -1.0
        u = i * m.resistance + m.ke * omega
        drop = drv.v_drop_0 * s + drv.r_drop * i
        d_eff = u / (v_bus - drop) if u >= 0.0 else u / (v_bus + drop)   # the sign of d is the sign of u
        limited = True
    eta = m.gear_efficiency
    p_emf = m.ke * omega * i
    torque = eta * m.kt * i if p_emf >= 0.0 else m.kt * i / eta
    p_mech = torque * omega
    ad = abs(d_eff)
    return MotorPoint(i, d_eff, torque, limited, d_eff * v_bus * i, ad * (drv.v_drop_0 * abs(i) + drv.r_drop * i * i),
                      m.resistance * i * i, p_emf - p_mech, p_mech)


class MotorConsts(NamedTuple):
    """The floats motor_torque needs, computed once (the same values MotorParams' properties give)."""

    resistance: float
    ke: float
    kt: float
    eta: float
    v_drop_0: float
    r_drop: float
    limit: float


def motor_consts(m: MotorParams, drv: DriverParams) -> MotorConsts:
    """Precompute a motor and driver's constants for the hot path."""
    return MotorConsts(m.resistance, m.ke, m.kt, m.gear_efficiency, drv.v_drop_0, drv.r_drop, drv.current_limit_a)


@njit(cache=True)
def motor_torque(duty: float, omega: float, v_bus: float, mc: MotorConsts) -> float:
    """Hot path: motor_point(...).torque with the same operations (compiled: the integrator's inner loop)."""
    R, ke, kt, eta, vd0, rd, lim = mc
    ad = abs(duty)
    den = R + ad * rd
    e = duty * v_bus - ke * omega
    i = (e - ad * vd0) / den
    if not i > 0.0:
        i = (e + ad * vd0) / den
        if not i < 0.0:
            return 0.0
    if i > lim:
        i = lim
    elif i < -lim:
        i = -lim
    return eta * kt * i if ke * omega * i >= 0.0 else kt * i / eta


def battery_ocv(soc: float, b: BatteryParams) -> float:
    """Open-circuit pack voltage (V) at a state of charge in [0, 1] (linear between the table's points)."""
    xs, ys = b.ocv_soc, b.ocv_cell_v
    s = 0.0 if soc < 0.0 else 1.0 if soc > 1.0 else soc
    j = bisect.bisect_right(xs, s)
    if j <= 0:
        return b.cells * ys[0]
    if j >= len(xs):
        return b.cells * ys[-1]
    x0, x1, y0, y1 = xs[j - 1], xs[j], ys[j - 1], ys[j]
    return b.cells * (y0 + (y1 - y0) * (s - x0) / (x1 - x0))


def bus_voltage(soc: float, i_battery: float, b: BatteryParams) -> float:
    """Terminal voltage (V): open-circuit voltage minus the internal resistance's drop at i_battery (A)."""
    return battery_ocv(soc, b) - b.internal_resistance_ohm * i_battery


# ---- the bridge as wired: EN-PWM fast decay, averaged over a PWM period (issue 28 item 2, not yet in the loop) ----
def _segment(i0: float, a: float, b: float, L: float, t: float) -> tuple[float, float, float]:
    """L di/dt = a - b i from i0 for up to t (s), stopped where i reaches 0 from either side: (time run, the
    current then, the integral of i over it)."""
    inf = a / b
    tau = L / b
    t_run = t
    if i0 != 0.0 and inf * i0 < 0.0:                        # heading through zero
        t_z = tau * math.log(1.0 - i0 / inf)
        if t_z < t:
            t_run = t_z
    e = math.exp(-t_run / tau)
    i1 = 0.0 if t_run < t else inf + (i0 - inf) * e
    return t_run, i1, inf * t_run + (i0 - inf) * tau * (1.0 - e)


def fast_decay_average(duty: float, omega: float, v_bus: float, inductance_h: float, m: MotorParams,
                       drv: DriverParams, v_diode: float, periods: int = 80) -> tuple[float, float]:
    """Mean armature current (A) and output torque (N m) of the L298 as the robot board drives it (PWM on EN, IN
    setting the direction): on, the bus through two switches (drop v_drop_0 + r_drop |i|); off, every switch
    open, the current returning to the bus through two flyback diodes (-(V + 2 v_diode)) until it reaches zero,
    then the motor is open (coasts: discontinuous conduction). Exact piecewise exponentials over the period
    (1 / pwm_hz) iterated to the periodic steady state; the torque is eta Kt i driving, Kt i / eta back-driven,
    per segment. Duty 0 coasts (0 A). No current regulation: the L298 has none. Not in the loop yet (PINMAP.md)."""
    if duty < 0.0:
        i, t = fast_decay_average(-duty, -omega, v_bus, inductance_h, m, drv, v_diode, periods)
        return -i, -t
    R, ke, eta, kt = m.resistance, m.ke, m.gear_efficiency, m.kt
    vd0, rd, L = drv.v_drop_0, drv.r_drop, inductance_h
    T = 1.0 / drv.pwm_hz
    e = ke * omega
    if duty <= 0.0:
        return 0.0, 0.0
    i = 0.0
    s_i = s_t = 0.0
    for p in range(periods):
        last = p == periods - 1
        s_i = s_t = 0.0
        for on, span in ((True, duty * T), (False, (1.0 - duty) * T)):
            left = span
            while left > 1e-15:
                if i == 0.0:
                    if not on:
                        break                               # open bridge: the motor coasts
                    if v_bus - e > vd0:
                        s = 1.0
                    elif v_bus - e < -vd0:
                        s = -1.0
                    else:
                        break                               # inside the switches' threshold: no current
                else:
                    s = 1.0 if i > 0.0 else -1.0
                a, b = ((v_bus - s * vd0 - e), R + rd) if on else ((-s * (v_bus + 2.0 * v_diode) - e), R)
                t_run, i, q = _segment(i, a, b, L, left)
                left -= t_run
                if last:
                    s_i += q
                    s_t += q * (eta * kt if s * omega >= 0.0 else kt / eta)
    return s_i / T, s_t / T
