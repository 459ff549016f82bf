"""The robot profile with infinite traction (issue 28 item 5's `traction` switch): the wheels tied to the body.

No slip: the body and wheels move by the paper's equations (plant.dynamics, the one source of the tied model)
with the robot's body (plant.robot_body.body_params) and the wheels' spin inertia I_w + J_rotor N^2 (J_rotor 0
with the `rotor` switch). The wheel torques come from the torque source (`motor` switch) or from the gearmotor,
driver and battery (plant.motor, evaluated at each substep's start and held over it). The gearbox friction is
the paper's smoothed Coulomb (`friction` switch) or the robot's Coulomb + viscous, smoothed by the paper's
fric_eps (the tied model has no stiction). The interface is RobotPlant's, for plant.robot_world.RobotSide.
A payload step keeps the velocity (the paper profile's rule), not the momentum.
"""
from __future__ import annotations

import math
from typing import Sequence

from .dynamics import derivs, plant_coeffs, rk4_period
from .motor import bus_voltage, motor_point
from .params import RobotParams
from .profiles import RobotProfile


class TiedDrive:
    """RobotPlant's attributes and advance() for wheels that cannot slip."""

    def __init__(self, prof: RobotProfile, params: RobotParams, pose: Sequence[float], physics_rate_hz: float,
                 torque_source: bool, paper_friction: bool):
        self.prof = prof
        self.rate = physics_rate_hz
        self.torque_source, self.paper_friction = torque_source, paper_friction
        x, y, th = (float(v) for v in pose)
        self._s = (x, y, th, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.stuck = [False, False, False, False]
        self.currents = [0.0, 0.0, 0.0, 0.0]
        self.limited = [False, False, False, False]
        self.soc = prof.battery.soc_start
        self.i_batt = 0.0
        self.v_bus = bus_voltage(self.soc, 0.0, prof.battery)
        self.acc_world = (0.0, 0.0)
        self.energy_j = self.slip_time_s = self.slip_dist_m = self.current_limit_s = self.driver_peak_w = 0.0
        self.set_params(params, impulsive=False)

    def set_params(self, params: RobotParams, impulsive: bool) -> None:
        """New true parameters (the velocity stays: the paper profile's payload rule; impulsive is ignored)."""
        self.params = params
        wf = self.prof.wheel_friction
        tied = params.replace(I_w=params.I_w + self.prof.motor.reflected_inertia,
                              fric=params.fric if self.paper_friction else 0.0)
        self.k = plant_coeffs(tied)
        self._tc, self._tv = wf.coulomb_nm, wf.viscous_nms

    # ---- a control period --------------------------------------------------------------------
    def advance(self, u: Sequence[float], dt: float) -> None:
        """dt (s) with u held: four wheel torques (N m, torque source) or four duties in [-1, 1]."""
        n = max(1, int(round(dt * self.rate)))
        h = dt / n
        k = self.k
        ir = 1.0 / k.r
        if self.torque_source and self.paper_friction:          # the paper profile's period, as World.advance
            T = tuple(float(v) for v in u)
            self._s = rk4_period(self._s, (T[0] * ir, T[1] * ir, T[2] * ir, T[3] * ir), k, h, n)
            self._last = T
        else:
            for _ in range(n):
                T = self._torques(u, self.om, h)
                self._s = rk4_period(self._s, (T[0] * ir, T[1] * ir, T[2] * ir, T[3] * ir), k, h, 1)
                self._last = T
        s, T = self._s, self._last
        ax, ay = derivs(s[2], s[3], s[4], s[5], T[0] * ir, T[1] * ir, T[2] * ir, T[3] * ir, k)[0:2]
        self.acc_world = (ax, ay)

    def _torques(self, u: Sequence[float], om: Sequence[float], h: float) -> tuple:
        """One substep's wheel torques (N m) at the wheels' rates om: the source's or the motors' (the battery,
        driver and energy figures advanced by h), minus the robot's friction when it is not the paper's."""
        if self.torque_source:
            T = [float(v) for v in u]
        else:
            m, drv, bat = self.prof.motor, self.prof.driver, self.prof.battery
            vbus = bus_voltage(self.soc, self.i_batt, bat)
            pts = [motor_point(float(u[i]), om[i], vbus, m, drv) for i in range(4)]
            T = [p.torque for p in pts]
            self.currents = [p.current for p in pts]
            self.limited = [p.limited for p in pts]
            ib = sum(p.duty_eff * p.current for p in pts)
            self.i_batt, self.v_bus = ib, vbus
            self.energy_j += vbus * ib * h
            self.soc -= ib * h / (3600.0 * bat.capacity_ah)
            self.driver_peak_w = max(self.driver_peak_w, pts[0].p_driver + pts[1].p_driver,
                                     pts[2].p_driver + pts[3].p_driver)
            if any(self.limited):
                self.current_limit_s += h
        if not self.paper_friction:
            ie = 1.0 / self.params.fric_eps
            T = [T[i] - (self._tc * math.tanh(om[i] * ie) + self._tv * om[i]) for i in range(4)]
        return tuple(T)

    # ---- read-outs (RobotPlant's) ------------------------------------------------------------
    @property
    def body(self) -> tuple:
        """(x, y, theta, x', y', theta') of the body."""
        return self._s[0:6]

    @property
    def psi(self) -> list:
        """Wheel angles (rad)."""
        return list(self._s[6:10])

    @property
    def om(self) -> list:
        """Wheel rates (rad/s): the body's velocity through the mecanum rows (no slip)."""
        s = self._s
        return list(derivs(s[2], s[3], s[4], s[5], 0.0, 0.0, 0.0, 0.0, self.k)[3:7])

    def wheel_rates(self) -> tuple:
        """The wheels' true rates (rad/s)."""
        return tuple(self.om)

    def state10(self) -> tuple:
        """(x, y, theta, x', y', theta', psi_0..3)."""
        return self._s
