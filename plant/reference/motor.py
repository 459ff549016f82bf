"""Inverse motor model: the PWM duty that makes a wheel torque at a wheel speed and bus voltage (float64).

The exact inverse of plant.motor's averaged forward model (same equations solved for d); the firmware
will mirror this function. Inputs are what a board has: the torque command (N m at the wheel), the wheel
speed from the encoders (rad/s) and the battery voltage it measures (V).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..profiles import DriverParams, MotorParams


@dataclass(frozen=True)
class MotorModel:
    """The constants the inverse needs (what the firmware would hold as parameters)."""

    kt: float            # N m/A at the wheel
    ke: float            # V s/rad at the wheel
    resistance: float    # ohm
    gear_efficiency: float
    v_drop_0: float      # V
    r_drop: float        # ohm
    current_limit_a: float

    @classmethod
    def from_parts(cls, m: MotorParams, drv: DriverParams) -> "MotorModel":
        """The model of a motor and driver (as plant.profiles gives them)."""
        return cls(m.kt, m.ke, m.resistance, m.gear_efficiency, drv.v_drop_0, drv.r_drop, drv.current_limit_a)


def current_for_torque(torque: float, omega: float, mm: MotorModel) -> float:
    """Armature current (A) for an output torque: eta Kt I when driving, Kt I / eta when back-driven;
    limited to the driver's current limit."""
    eta = mm.gear_efficiency
    i_drive = torque / (eta * mm.kt)
    i = i_drive if i_drive * omega >= 0.0 else torque * eta / mm.kt
    lim = mm.current_limit_a
    return lim if i > lim else -lim if i < -lim else i


def duty_for_torque(torque: float, omega: float, v_bus: float, mm: MotorModel) -> float:
    """Signed duty in [-1, 1] (unquantised; saturated) for `torque` at `omega` with the bus at v_bus.

    Solves I (R + |d| r_drop) = d V - |d| v_drop_0 sgn(I) - Ke omega for d at the wanted current I.
    """
    if not v_bus > 0.0:
        return 0.0
    i = current_for_torque(torque, omega, mm)
    u = i * mm.resistance + mm.ke * omega
    den = v_bus
    if i != 0.0:
        s = 1.0 if i > 0.0 else -1.0
        drop = mm.v_drop_0 * s + mm.r_drop * i
        den = v_bus - drop if u >= 0.0 else v_bus + drop
    if not den > 0.0:            # the driver's drop takes the whole bus: full duty in the wanted direction
        return 1.0 if u >= 0.0 else -1.0
    d = u / den
    if not math.isfinite(d):
        return 0.0
    return -1.0 if d < -1.0 else 1.0 if d > 1.0 else d


def model_of(params) -> MotorModel:
    """The inverse model as the firmware holds it: MOTOR_*, GEAR_EFF, DRV_* of firmware/params.toml."""
    return MotorModel(params.MOTOR_KT, params.MOTOR_KE, params.MOTOR_R, params.GEAR_EFF, params.DRV_VDROP,
                      params.DRV_RDROP, params.DRV_ILIM)


def duty_counts(torque4, ticks4, dt: float, battery_mv: int, mm: MotorModel, cpr: float,
                pwm_max: int) -> tuple[tuple, bool]:
    """Stage 6 (PIPELINE.md): the four wheels' duties in analogWrite steps, -pwm_max..pwm_max (round half
    up), for the torques at the wheel speeds of the last encoder interval (ticks / dt) and the measured
    battery; all 0 when battery_mv is 0. Also True when a wheel is at full scale (DUTY_SATURATED)."""
    if battery_mv == 0:
        return (0, 0, 0, 0), False
    v_bus = battery_mv * 0.001
    k = 2.0 * math.pi / cpr / dt
    floor = math.floor
    n0 = int(floor(duty_for_torque(float(torque4[0]), ticks4[0] * k, v_bus, mm) * pwm_max + 0.5))
    n1 = int(floor(duty_for_torque(float(torque4[1]), ticks4[1] * k, v_bus, mm) * pwm_max + 0.5))
    n2 = int(floor(duty_for_torque(float(torque4[2]), ticks4[2] * k, v_bus, mm) * pwm_max + 0.5))
    n3 = int(floor(duty_for_torque(float(torque4[3]), ticks4[3] * k, v_bus, mm) * pwm_max + 0.5))
    return (n0, n1, n2, n3), abs(n0) >= pwm_max or abs(n1) >= pwm_max or abs(n2) >= pwm_max or abs(n3) >= pwm_max
