"""Table 6's body: its mass, centre of mass and inertia from the parts, and its equations for wheels on a rectangle.

Parts (plant/robot.toml [body]): a uniform chassis plate, four motors fixed to it inboard of the wheels, the
two batteries and the electronics as point masses; the four wheels (what spins) at (+-a, +-b) with a the half
wheelbase and b the half track (FL (+a, +b), FR (+a, -b), RL (-a, +b), RR (-a, -b)). The platform is
everything but the wheels: m_p, its centre of mass at body (l, l) (the paper's form; the placement is chosen
so, and derive() refuses a body whose centre is off the diagonal), I_p about that centre.

Equations (the paper-form model of plant.dynamics generalised to a rectangle; derived from the kinetic
energy T = 1/2 m_p |v_c|^2 + 1/2 I_p w^2 + sum_i 1/2 m_w |v_i|^2, wheel spin apart):

    G_b = [[Mt, 0, -m_p l (s + c)], [0, Mt, m_p l (c - s)], [., ., I_p + 2 m_p l^2 + 4 m_w (a^2 + b^2)]]
    K_b = [[0, 0, -m_p l w (c - s)], [0, 0, -m_p l w (s + c)], [0, 0, 0]],     Mt = m_p + 4 m_w

and the mecanum rows [1, -1, -L], [1, 1, L], [1, 1, -L], [1, -1, L] with L = a + b: a 45 deg roller's rolling
speed is the contact point's (v_x - w y_i) +- (v_y + w x_i), so only the sum a + b enters the kinematics and
only a^2 + b^2 the inertia. The numpy functions are for tests; plant.robot_kernel integrates the same model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .params import RobotParams
from .profiles import BodyParams, RobotProfile

SQRT2 = math.sqrt(2.0)
# wheel positions as signs of (half wheelbase, half track), order FL FR RL RR
WHEEL_SIGNS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))


@dataclass(frozen=True)
class BodyMass:
    """What derive() finds: the platform (m_p, l, I_p about its centre), the wheels and the whole robot."""

    m_p: float
    com_x: float
    com_y: float
    I_p: float            # about the platform's centre of mass
    I_q: float            # about Q: I_p + m_p (com_x^2 + com_y^2) = Lambda_3 when com_x = com_y
    m_w: float
    I_w: float
    r: float
    half_wheelbase: float
    half_track: float

    @property
    def mass_total(self) -> float:
        """Platform plus wheels (kg)."""
        return self.m_p + 4.0 * self.m_w

    @property
    def l(self) -> float:  # noqa: E743 - the paper's name
        """The centre of mass offset along each body axis (m)."""
        return self.com_x


def point_masses(b: BodyParams) -> list[tuple[float, float, float]]:
    """The platform's parts other than the plate as (mass, x, y) in body coordinates (m from Q)."""
    a, t = b.half_wheelbase_m, b.half_track_m - b.motor_inset_m
    out = [(b.motor_kg, sx * a, sy * t) for sx, sy in WHEEL_SIGNS]
    out.append((b.battery_motor_kg, b.battery_offset_m, b.battery_offset_m))
    out.append((b.battery_logic_kg, 0.0, 0.0))
    out.append((b.electronics_kg, 0.0, 0.0))
    return out


def derive(b: BodyParams) -> BodyMass:
    """The platform's mass, centre of mass and inertia from the parts (ConfigError if the centre is off the
    body diagonal: the paper-form model and the controller's Lambda need it at (l, l))."""
    parts = point_masses(b)
    m_p = b.chassis_kg + sum(m for m, _, _ in parts)
    cx = sum(m * x for m, x, _ in parts) / m_p
    cy = sum(m * y for m, _, y in parts) / m_p
    if abs(cx - cy) > 1e-12 * max(1.0, abs(cx)):
        raise ConfigError(f"[body] puts the platform's centre of mass at ({cx:.4f}, {cy:.4f}) m, off the body "
                          "diagonal; the model needs it at (l, l): place the parts symmetrically about it")
    plate = b.chassis_kg * (b.chassis_length_m ** 2 + b.chassis_width_m ** 2) / 12.0
    i_q = plate + sum(m * (x * x + y * y) for m, x, y in parts)
    i_p = i_q - m_p * (cx * cx + cy * cy)
    r = b.wheel_radius
    i_w = b.wheel_kg * (b.wheel_gyration * r) ** 2
    return BodyMass(m_p, cx, cy, i_p, i_q, b.wheel_kg, i_w, r, b.half_wheelbase_m, b.half_track_m)


def body_params(prof: RobotProfile, base: RobotParams | None = None) -> RobotParams:
    """The true RobotParams of the robot profile's body: r, m_w, I_w, m_p, l, I_p from derive(), and d with
    phi = 0 so that the paper-form lever 2 d sin(pi/4) is a + b (friction and torque fields from base)."""
    bm = derive(prof.body)
    base = base if base is not None else RobotParams()
    return base.replace(r=bm.r, l=bm.l, d=prof.body.lever / SQRT2, m_p=bm.m_p, m_w=bm.m_w, I_p=bm.I_p,
                        I_w=bm.I_w, phi=0.0)


def body_summary(prof: RobotProfile | None, params: RobotParams) -> dict[str, float]:
    """The body that runs, as a recording and `hil sim --json` name it: wheel radius, total mass, wheelbase and
    track (m); for the paper profile its wheels at 45 deg on the circle of radius d (wheelbase = track = sqrt(2) d)."""
    if prof is None:
        side = params.d * SQRT2
        return {"wheel_radius_m": params.r, "mass_total_kg": params.m_p + 4.0 * params.m_w,
                "wheelbase_m": side, "track_m": side}
    return {"wheel_radius_m": params.r, "mass_total_kg": params.m_p + 4.0 * params.m_w,
            "wheelbase_m": 2.0 * prof.body.half_wheelbase_m, "track_m": 2.0 * prof.body.half_track_m}


# ---- the equations (numpy, for tests) --------------------------------------------------------------------
def mecanum_rows(a: float, b: float) -> np.ndarray:
    """4 x 3 mecanum matrix for wheels at (+-a, +-b) (rows FL FR RL RR): r psi' = rows @ body velocity."""
    L = a + b
    return np.array([[1.0, -1.0, -L], [1.0, 1.0, L], [1.0, 1.0, -L], [1.0, -1.0, L]])


def G_b(theta: float, m_p: float, l: float, I_p: float, m_w: float, a: float, b: float) -> np.ndarray:
    """The body's inertia matrix (3 x 3, generalized coordinates x, y, theta of Q)."""
    s, c = math.sin(theta), math.cos(theta)
    Mt, ml = m_p + 4.0 * m_w, m_p * l
    izz = I_p + 2.0 * m_p * l * l + 4.0 * m_w * (a * a + b * b)
    return np.array([[Mt, 0.0, -ml * (s + c)], [0.0, Mt, ml * (c - s)], [-ml * (s + c), ml * (c - s), izz]])


def K_b(theta: float, w: float, m_p: float, l: float) -> np.ndarray:
    """The body's Coriolis/centripetal matrix: K_b p' is the velocity term of the Lagrangian of G_b."""
    s, c = math.sin(theta), math.cos(theta)
    ml = m_p * l
    return np.array([[0.0, 0.0, -ml * w * (c - s)], [0.0, 0.0, -ml * w * (s + c)], [0.0, 0.0, 0.0]])


def body_accel(theta: float, v, f, m_p: float, l: float, I_p: float, m_w: float, a: float, b: float) -> np.ndarray:
    """p'' = G_b^-1 (X^T f - K_b p') for contact forces f (4, along the rollers in tau units, N)."""
    s, c = math.sin(theta), math.cos(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    X = mecanum_rows(a, b) @ R.T
    v = np.asarray(v, dtype=float)
    rhs = X.T @ np.asarray(f, dtype=float) - K_b(theta, v[2], m_p, l) @ v
    return np.linalg.solve(G_b(theta, m_p, l, I_p, m_w, a, b), rhs)
