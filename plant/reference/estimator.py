"""Stage 1, estimator: encoders + gyro + heading -> est_pos, est_vel (PIPELINE.md stage 1)."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

from ..params import ControllerParams
from ..sensors import wrap_pi

J1 = (-1.0, 1.0, 1.0, -1.0)
J2 = (-1.0, 1.0, -1.0, 1.0)


@dataclass(frozen=True)
class EstimatorState:
    """Pose (theta unwrapped), world velocity, last encoder counts, and the first-frame flag."""

    pos: tuple = (0.0, 0.0, 0.0)
    vel: tuple = (0.0, 0.0, 0.0)
    enc_prev: tuple = (0, 0, 0, 0)
    first: bool = True


def reset(pose: Sequence[float]) -> EstimatorState:
    """State after HIL_RESET: the given pose, zero velocity, next frame is the first."""
    return EstimatorState(pos=(float(pose[0]), float(pose[1]), float(pose[2])))


def rebaseline(state: EstimatorState) -> EstimatorState:
    """After a link loss: keep the pose, take a new encoder baseline on the next frame."""
    return replace(state, vel=(0.0, 0.0, 0.0), first=True)


def _int32_diff(a: int, b: int) -> int:
    d = (a - b) & 0xFFFFFFFF
    return d - (1 << 32) if d >= (1 << 31) else d


def update(state: EstimatorState, frame: Mapping, params: ControllerParams) -> EstimatorState:
    """One estimator step on a HIL_SENSOR_FRAME dict; pure."""
    c = params.constants
    dt = 1.0 / params.CTRL_RATE
    x, y, th_prev = state.pos
    heading = frame["heading"] * c.HEADING_RAD_PER_LSB
    th = th_prev + wrap_pi(heading - wrap_pi(th_prev))
    e = frame["enc"]
    enc = (int(e[0]), int(e[1]), int(e[2]), int(e[3]))
    if state.first:
        return EstimatorState(pos=(x, y, th), vel=(0.0, 0.0, 0.0), enc_prev=enc, first=False)
    omega_gyro = frame["gyro_z"] / c.GYRO_LSB_PER_DPS * math.pi / 180.0
    k = 2.0 * math.pi / params.ENC_CPR / dt
    ep = state.enc_prev
    d = [enc[0] - ep[0], enc[1] - ep[1], enc[2] - ep[2], enc[3] - ep[3]]
    if max(d) >= (1 << 31) or min(d) < -(1 << 31):
        d = [_int32_diff(enc[i], ep[i]) for i in range(4)]
    w0, w1, w2, w3 = d[0] * k, d[1] * k, d[2] * k, d[3] * k
    r = params.R_WHEEL
    vb0 = r * (w0 + w1 + w2 + w3) / 4.0
    vb1 = r * (-w0 + w1 + w2 - w3) / 4.0
    th_mid = th_prev + 0.5 * (th - th_prev)
    cs, sn = math.cos(th_mid), math.sin(th_mid)
    v = (cs * vb0 - sn * vb1, sn * vb0 + cs * vb1, omega_gyro)
    return EstimatorState(pos=(x + v[0] * dt, y + v[1] * dt, th), vel=v, enc_prev=enc, first=False)


def body_rate_from_wheels(w: Sequence[float], params: ControllerParams) -> float:
    """Body yaw rate r sum(J_i2 w_i) / (4 L^2) (step 4's third row; the firmware uses the gyro instead)."""
    L = params.lever
    return params.R_WHEEL * sum(J2[i] * L * w[i] for i in range(4)) / (4.0 * L * L)
