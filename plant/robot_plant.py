"""The robot profile's physics: a body on four slipping wheels driven by DC gearmotors from a battery.

State: body pose and world velocity (x, y, theta, x', y', theta') and each wheel's angle and rate
(psi_i, psi'_i), wheel order FL FR RL RR. The wheels are no longer tied to the body: each wheel's rim
pushes the floor through a regularised Coulomb contact, f = mu N_i tanh(v_slip / v_s) along the roller
axis (physical force; sqrt(2) f_tau in the paper's tau units), with N_i the wheel's normal load (static
share of the centre of mass at body (c, c), plus load transfer from the last acceleration). Each axle has
Karnopp stick-slip friction (Coulomb + viscous when turning; held at zero up to the break-away torque).

    body:   G_b(p) p'' + K(p, p') p' = X^T f        G_b: m_p + 4 m_w, I_p + 2 m_p l^2 + 4 m_w (a^2 + b^2)
    wheel:  I_s psi_i'' = T_motor,i - T_fric,i - r f_i,   I_s = I_w + J_rotor N^2

with the wheels at (+-a, +-b) on the chassis rectangle (plant/robot.toml [body]; plant.robot_body derives
these equations and the body's mass and inertia), lever L = a + b. So the wheels' yaw share of the inertia
is the kinetic-energy one (4 m_w (a^2 + b^2) + 4 I_s L^2 / r^2), not the paper's 8 (m_w + I_w/r^2) d^2 / 2. Integration: RK4 at physics.rate_hz with the duty, bus
voltage, normal loads and stick flags held over each substep (the stick test runs between substeps).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from . import robot_kernel
from .errors import ConfigError
from .motor import bus_voltage
from .params import RobotParams
from .profiles import RobotProfile

GRAVITY = 9.80665
SQRT2 = robot_kernel.SQRT2
MAX_LAMBDA_H = 1.5      # largest (estimated) |lambda| h accepted: 500 Hz gives 0.97 and matches 1000 Hz to 1e-4;
#                       250 Hz (1.9) and a robot without rotor inertia at 500 Hz (3.2) give spurious slip


class BodyCoeffs:
    """Constants of the body and wheels for one set of true parameters."""

    def __init__(self, p: RobotParams, prof: RobotProfile):
        self.ax, self.ay = prof.body.half_wheelbase_m, prof.body.half_track_m   # wheels at (+-ax, +-ay)
        self.Mt = p.m_p + 4.0 * p.m_w
        self.ml = p.m_p * p.l
        self.Izz = 2.0 * p.m_p * p.l ** 2 + p.I_p + 4.0 * p.m_w * (self.ax ** 2 + self.ay ** 2)
        self.schur = self.Izz - 2.0 * self.ml * self.ml / self.Mt
        self.L = self.ax + self.ay              # plant.robot_body: only the sum enters the kinematics
        self.r = p.r
        self.Is = p.I_w + prof.motor.reflected_inertia
        self.com = self.ml / self.Mt            # centre of mass of body + wheels at body (com, com)

    def momentum(self, th: float, v: Sequence[float]) -> tuple[float, float, float]:
        """G_b(theta) p' (generalized momentum of the body, wheels' spin excluded)."""
        s, c = math.sin(th), math.cos(th)
        ga, gb = -self.ml * (s + c), self.ml * (c - s)
        return (self.Mt * v[0] + ga * v[2], self.Mt * v[1] + gb * v[2], ga * v[0] + gb * v[1] + self.Izz * v[2])

    def solve(self, th: float, f0: float, f1: float, f2: float) -> tuple[float, float, float]:
        """G_b(theta)^-1 (f0, f1, f2) in closed form (as plant.dynamics.derivs)."""
        s, c = math.sin(th), math.cos(th)
        ga, gb = -self.ml * (s + c), self.ml * (c - s)
        aw = (f2 - (ga * f0 + gb * f1) / self.Mt) / self.schur
        return (f0 - ga * aw) / self.Mt, (f1 - gb * aw) / self.Mt, aw


def stiffest_mode(k: BodyCoeffs, prof: RobotProfile) -> float:
    """An upper estimate (1/s) of the fastest decay of the contact: the wheel's (contact + back-EMF damping
    over its spin inertia) and the body's (contact over its mass), at twice a static wheel load."""
    tr, m = prof.traction, prof.motor
    c = tr.mu * 2.0 * k.Mt * GRAVITY / 4.0 / (2.0 * tr.slip_speed_mps)      # slope of f(v_slip), tau units
    wheel = (k.r ** 2 * c + m.gear_efficiency * m.kt * m.ke / m.resistance) / k.Is
    body = c * (2.0 / k.Mt + k.L ** 2 / k.Izz)
    return max(wheel, body)


def check_physics_rate(prof: RobotProfile, params: RobotParams, rate_hz: float) -> None:
    """Refuse (ConfigError) a physics rate at which the contact's stiffest mode would be under-resolved."""
    lam = stiffest_mode(BodyCoeffs(params, prof), prof)
    if lam / rate_hz > MAX_LAMBDA_H:
        raise ConfigError(f"physics rate_hz={rate_hz:g} is too low for this robot: its stiffest mode is "
                          f"{lam:.0f} 1/s; set [physics] rate_hz >= {math.ceil(lam / MAX_LAMBDA_H)}")


def _vector(lo: int, n: int, kind, doc: str) -> property:
    """An attribute over S[lo:lo + n]: a tuple, a list, or (kind bool) a list of flags stored as 1.0 / 0.0."""
    hi = lo + n
    if kind is bool:
        def get(self):
            return [x != 0.0 for x in self._S[lo:hi].tolist()]
    elif kind is tuple:
        def get(self):
            return tuple(self._S[lo:hi].tolist())
    else:
        def get(self):
            return self._S[lo:hi].tolist()

    def put(self, value) -> None:
        self._S[lo:hi] = [float(v) for v in value]
    return property(get, put, doc=doc)


def _scalar(i: int, doc: str) -> property:
    """An attribute over S[i] (a Python float)."""
    def get(self) -> float:
        return float(self._S[i])

    def put(self, value: float) -> None:
        self._S[i] = value
    return property(get, put, doc=doc)


class RobotPlant:
    """Integrates the robot profile's physics; advance(duty4, dt) with the four duties held."""

    def __init__(self, prof: RobotProfile, params: RobotParams, pose: Sequence[float], physics_rate_hz: float,
                 torque_source: bool = False):
        self.prof = prof
        self._S = np.zeros(robot_kernel.N_S)     # the whole state (robot_kernel.S_*): the attributes below read it
        self.rate = physics_rate_hz
        self.body = (float(pose[0]), float(pose[1]), float(pose[2]), 0.0, 0.0, 0.0)
        self.psi = [0.0, 0.0, 0.0, 0.0]
        self.om = [0.0, 0.0, 0.0, 0.0]
        self.stuck = [True, True, True, True]
        self.soc = prof.battery.soc_start
        self.i_batt = 0.0
        self.v_bus = bus_voltage(self.soc, 0.0, prof.battery)
        self.acc_body = (0.0, 0.0)               # last body-frame acceleration (load transfer)
        self.acc_world = (0.0, 0.0)
        self.params = params
        self.k = BodyCoeffs(params, prof)
        check_physics_rate(prof, params, physics_rate_hz)
        self._fixed = robot_kernel.profile_constants(prof, GRAVITY)
        self._c_for = None                       # the BodyCoeffs the kernel's constants were made for
        self._ocv_soc = np.array(prof.battery.ocv_soc, dtype=np.float64)
        self._ocv_v = np.array(prof.battery.ocv_cell_v, dtype=np.float64)
        if torque_source:                        # the `motor` switch (plant.robot_ideal): advance() takes torques
            self._fixed, self._ocv_v = robot_kernel.torque_source_constants(self._fixed), np.ones_like(self._ocv_v)
        # currents, limited and the run totals (energy_j, slip_time_s, slip_dist_m, current_limit_s,
        # driver_peak_w) start at 0 in the state array

    # ---- parameters --------------------------------------------------------------------------
    def set_params(self, params: RobotParams, impulsive: bool) -> None:
        """New true parameters; impulsive (a payload landing at rest in the world) conserves the body's
        generalized momentum G_b p', so the velocity drops instead of staying continuous."""
        if params is self.params:
            return
        old = self.k
        self.params, self.k = params, BodyCoeffs(params, self.prof)
        if impulsive:
            x, y, th, vx, vy, w = self.body
            h = old.momentum(th, (vx, vy, w))
            nvx, nvy, nw = self.k.solve(th, *h)
            self.body = (x, y, th, nvx, nvy, nw)

    # ---- one substep's pieces ----------------------------------------------------------------
    def normal_loads(self) -> tuple[float, float, float, float]:
        """N_i (N): rigid-plate share of the centre of mass at (c, c) plus load transfer of the last
        body-frame acceleration at the centre-of-gravity height (wheels at (+-a, +-b), FL FR RL RR)."""
        # sum N x_i = W c - M a_x h, sum N y_i = W c - M a_y h; N_i = W/4 + mx x_i / (4 a^2) + my y_i / (4 b^2)
        return robot_kernel.normal_loads(self._consts(), self.acc_body[0], self.acc_body[1])

    def _consts(self) -> np.ndarray:
        """The kernel's constants for the body coefficients in force (made again when they change)."""
        if self._c_for is not self.k:
            self._c, self._c_for = robot_kernel.constants(self.k, self._fixed), self.k
        return self._c

    # ---- a control period --------------------------------------------------------------------
    def advance(self, duty: Sequence[float], dt: float) -> None:
        """Integrate dt (s) with the four duties in [-1, 1] held (substeps of 1 / physics rate): per substep the
        bus voltage, normal loads and stick test, the drivers' currents, then RK4 with them held
        (plant.robot_kernel.advance, compiled, on the state array)."""
        n = max(1, int(round(dt * self.rate)))
        d0, d1, d2, d3 = duty
        robot_kernel.advance(self._S, self._consts(), self._ocv_soc, self._ocv_v, float(d0), float(d1), float(d2),
                             float(d3), n, dt / n)

    # ---- the state, as attributes (views of the state array: reading gives a copy, assigning writes it) ---
    body = _vector(robot_kernel.S_BODY, 6, tuple, "(x, y, theta, x', y', theta') of the body")
    psi = _vector(robot_kernel.S_PSI, 4, list, "wheel angles (rad)")
    om = _vector(robot_kernel.S_OM, 4, list, "wheel rates (rad/s)")
    stuck = _vector(robot_kernel.S_STUCK, 4, bool, "per wheel: held by stiction")
    currents = _vector(robot_kernel.S_CUR, 4, list, "armature currents (A) at the last substep's start")
    limited = _vector(robot_kernel.S_LIM, 4, bool, "per wheel: the driver's current limit acted")
    acc_body = _vector(robot_kernel.S_ACCB, 2, tuple, "last body-frame acceleration (load transfer)")
    acc_world = _vector(robot_kernel.S_ACCW, 2, tuple, "last world-frame acceleration")
    soc = _scalar(robot_kernel.S_SOC, "battery state of charge")
    i_batt = _scalar(robot_kernel.S_IBATT, "battery current (A)")
    v_bus = _scalar(robot_kernel.S_VBUS, "battery terminal voltage (V) of the last substep")
    energy_j = _scalar(robot_kernel.S_ENERGY, "drawn from the battery (J)")
    slip_time_s = _scalar(robot_kernel.S_SLIPT, "time with any wheel beyond the creep (|v_slip| > v_s)")
    slip_dist_m = _scalar(robot_kernel.S_SLIPD, "integral of mean |slip speed| (m)")
    current_limit_s = _scalar(robot_kernel.S_CLIM, "time with a driver at its current limit")
    driver_peak_w = _scalar(robot_kernel.S_DRVPK, "the hotter driver's dissipation (front pair, rear pair)")

    # ---- read-outs ---------------------------------------------------------------------------
    def wheel_rates(self) -> tuple[float, float, float, float]:
        """The wheels' true rates (rad/s)."""
        return tuple(self.om)  # type: ignore[return-value]

    def state10(self) -> tuple:
        """(x, y, theta, x', y', theta', psi_0..3): the paper profile's state layout."""
        return tuple(self._S[0:10].tolist())

    def kinetic_energy(self) -> float:
        """Body plus wheel-spin kinetic energy (J)."""
        th, vx, vy, w = self.body[2:6]
        hm = self.k.momentum(th, (vx, vy, w))
        return 0.5 * (hm[0] * vx + hm[1] * vy + hm[2] * w) + 0.5 * self.k.Is * sum(o * o for o in self.om)


def warm_kernel() -> float:
    """Load the compiled substeps (plant.robot_kernel: numba's on-disk cache, a compile on a fresh checkout) with
    one period of a robot at rest, so a measurement or a worker pays for it before its first run; the seconds."""
    import time

    from .profiles import load_robot

    t0 = time.perf_counter()
    prof = load_robot()
    from .robot_body import body_params

    RobotPlant(prof, body_params(prof), (0.0, 0.0, 0.0), prof.physics.rate_hz).advance((0.0, 0.0, 0.0, 0.0), 0.01)
    return time.perf_counter() - t0
