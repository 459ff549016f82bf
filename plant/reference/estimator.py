"""Stage 1, estimator: encoders + gyro + heading -> est_pos, est_vel (PIPELINE.md stage 1), with the heading
filter (1.7) and the wall correction from the rangers (1.8)."""
from __future__ import annotations

import math
import struct
from functools import lru_cache
from typing import Mapping, NamedTuple, Optional, Sequence

from ..params import ControllerParams
from ..sensors import wrap_pi

remainder = math.remainder
_PI, _NEG_PI, _TWO_PI = math.pi, -math.pi, 2.0 * math.pi
_I32_LO, _I32_HI = -(1 << 31), (1 << 31) - 1
J1 = (-1.0, 1.0, 1.0, -1.0)
J2 = (-1.0, 1.0, -1.0, 1.0)


class EstimatorState(NamedTuple):
    """Pose (theta unwrapped), world velocity, last encoder counts, the first-frame flag, the last frame's
    time_us and the interval dt (s) the last update used (immutable)."""

    pos: tuple = (0.0, 0.0, 0.0)
    vel: tuple = (0.0, 0.0, 0.0)
    enc_prev: tuple = (0, 0, 0, 0)
    first: bool = True
    prev_time_us: int = 0
    dt: float = 0.0
    resync: bool = False       # a link loss just ended: the next update does not feed the adaptation
    rebased: bool = False      # the last update spans a link loss or a long gap (no adaptation)
    th_ahrs: float = 0.0       # the AHRS heading unwrapped (rad): pos[2] without the filter's offset
    heading_prev: int = 0      # the last frame's heading sample (int16)
    head_delta: float = 0.0    # heading filter: fused - AHRS heading, in heading LSB (1.7)
    head_lsb: int = 0          # the fused heading as a binary angle (int16)
    wall_next: int = 6         # wall correction (1.8): next ranger of the last HIL_RANGES to consider
    wall_time: Optional[int] = None   # time_us of the HIL_RANGES being worked through (None: none yet)


def reset(pose: Sequence[float]) -> EstimatorState:
    """State after HIL_RESET: the given pose, zero velocity, next frame is the first."""
    return EstimatorState(pos=(float(pose[0]), float(pose[1]), float(pose[2])), th_ahrs=float(pose[2]))


def rebaseline(state: EstimatorState) -> EstimatorState:
    """After a link loss: the next update integrates the whole displacement but skips the adaptation."""
    return state._replace(resync=True)


def frame_interval(state: EstimatorState, time_us: int, params: ControllerParams) -> tuple[float, bool]:
    """(dt, long_gap) of a frame: the real interval (uint32 time_us difference) / 1e6, or the nominal
    period_us / 1e6 (= 1/CTRL_RATE when that is whole microseconds) when the difference is 0 or on a
    first frame; long_gap when above LINK_LOSS_N periods."""
    nominal = period_us(params) / 1e6
    if state.first:
        return nominal, False
    diff = (int(time_us) - int(state.prev_time_us)) & 0xFFFFFFFF
    if diff == 0:
        return nominal, False
    return diff / 1e6, diff > int(params.LINK_LOSS_N) * period_us(params)


def period_us(params: ControllerParams) -> int:
    """The control period in whole board microseconds (as the firmware's Model.period_us)."""
    return int(1e6 / params.CTRL_RATE)


@lru_cache(maxsize=64)
def as_float32(x: float) -> float:
    """x rounded to float32: the value the firmware holds for a parameter (PARAM_SET carries float32)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _int32_diff(a: int, b: int) -> int:
    d = (a - b) & 0xFFFFFFFF
    return d - (1 << 32) if d >= (1 << 31) else d


def heading_filter(params: ControllerParams) -> Optional[tuple[float, float]]:
    """(keep, klat) of the complementary heading filter (1.7), or None when it is off (HEAD_TAU = HEAD_LATENCY
    = 0): keep = HEAD_TAU / (HEAD_TAU + dt) per frame, klat = (1 - keep) HEAD_LATENCY; dt the nominal period."""
    tau, lat = float(params.extra["HEAD_TAU"]), float(params.extra["HEAD_LATENCY"])
    if not (tau > 0.0 or lat > 0.0):
        return None
    dtn = period_us(params) / 1e6
    return tau / (tau + dtn), dtn / (tau + dtn) * lat


def update(state: EstimatorState, frame: Mapping, params: ControllerParams) -> EstimatorState:
    """One estimator step on a HIL_SENSOR_FRAME dict; pure. dt is the frame interval (frame_interval)."""
    c = params.constants
    t_us = int(frame["time_us"])
    dt, long_gap = frame_interval(state, t_us, params)
    no_adapt = long_gap or state.resync
    x, y, _ = state.pos
    th_prev = state.th_ahrs
    lsb_rad = c.HEADING_RAD_PER_LSB
    h = int(frame["heading"])
    heading = h * lsb_rad
    # wrap_pi twice, inlined: remainder to [-pi, pi], then -pi -> pi
    wp = remainder(th_prev, _TWO_PI)
    if wp == _NEG_PI:
        wp = _PI
    dh = remainder(heading - wp, _TWO_PI)
    if dh == _NEG_PI:
        dh = _PI
    th_a = th_prev + dh
    e = frame["enc"]
    e0, e1, e2, e3 = int(e[0]), int(e[1]), int(e[2]), int(e[3])
    enc = (e0, e1, e2, e3)
    walls = (state.wall_next, state.wall_time)
    if state.first:
        return EstimatorState((x, y, th_a), (0.0, 0.0, 0.0), enc, False, t_us, dt, False, False, th_a, h, 0.0, h,
                              *walls)
    gyro = frame["gyro_z"]
    omega_gyro = gyro / c.GYRO_LSB_PER_DPS * math.pi / 180.0
    # the heading filter (1.7) on its offset from the AHRS heading, in LSB; off: theta is the AHRS heading
    filt = heading_filter(params)
    delta, hl, th = 0.0, h, th_a
    if filt is not None:
        keep, klat = filt
        if not (long_gap or state.resync):
            dcount = ((h - state.heading_prev + 32768) & 0xFFFF) - 32768
            lsb_per_gyro = c.HEADING_LSB_PER_TURN / (360.0 * c.GYRO_LSB_PER_DPS)
            delta = keep * (state.head_delta - dcount) + (keep * dt + klat) * lsb_per_gyro * gyro
        n = round(delta)                    # half to even, as lrintf
        hl = ((h + n + 32768) & 0xFFFF) - 32768
        th = th_a + n * lsb_rad
    # the wheel radius and counts per revolution as the firmware holds them (float32): their
    # rounding would otherwise show as a scale difference growing with the distance travelled
    r = as_float32(params.R_WHEEL)
    k = 2.0 * math.pi / as_float32(params.ENC_CPR) / dt
    p0, p1, p2, p3 = state.enc_prev
    d0, d1, d2, d3 = e0 - p0, e1 - p1, e2 - p2, e3 - p3
    if not (_I32_LO <= d0 <= _I32_HI and _I32_LO <= d1 <= _I32_HI and _I32_LO <= d2 <= _I32_HI and _I32_LO <= d3 <= _I32_HI):
        d0, d1, d2, d3 = _int32_diff(e0, p0), _int32_diff(e1, p1), _int32_diff(e2, p2), _int32_diff(e3, p3)
    w0, w1, w2, w3 = d0 * k, d1 * k, d2 * k, d3 * k
    vb0 = r * (w0 + w1 + w2 + w3) / 4.0
    vb1 = r * (-w0 + w1 + w2 - w3) / 4.0
    # the chord: the mean of the rotations at the last and this heading (R(theta_mid) cos(dtheta/2))
    th_p = state.pos[2]
    cs = 0.5 * (math.cos(th_p) + math.cos(th))
    sn = 0.5 * (math.sin(th_p) + math.sin(th))
    v0, v1 = cs * vb0 - sn * vb1, sn * vb0 + cs * vb1
    return EstimatorState((x + v0 * dt, y + v1 * dt, th), (v0, v1, omega_gyro), enc, False, t_us, dt, False,
                          no_adapt, th_a, h, delta, hl, *walls)


def ranger_lsb(bearing: float, c) -> int:
    """A ranger's bearing as a binary angle (uint16 heading LSB), rounded half away from zero as the firmware."""
    v = bearing * (c.HEADING_LSB_PER_TURN / (2.0 * math.pi))
    return int(math.floor(v + 0.5) if v >= 0 else math.ceil(v - 0.5)) & 0xFFFF


def walls(state: EstimatorState, range_mm: Optional[Sequence[int]], range_time_us: int,
          params: ControllerParams, coverage: Optional[dict] = None) -> EstimatorState:
    """Wall correction (1.8) after update(): at most one valid reading of the last HIL_RANGES per step whose beam
    meets a known wall within WALL_INC of its normal; the coordinate normal to that wall moves by WALL_GAIN times
    the innovation (the mount coordinate the range implies minus the estimate's) when within WALL_GATE.
    ``coverage``: a dict counting the branch taken (wall.off, wall.no_reading, wall.gate_accept/reject) and
    the largest |innovation| seen (wall.max_innovation_um), or None."""
    gain = float(params.extra["WALL_GAIN"])
    if not gain > 0.0 or range_mm is None:
        if coverage is not None:
            coverage["wall.off" if not gain > 0.0 else "wall.no_reading"] = coverage.get(
                "wall.off" if not gain > 0.0 else "wall.no_reading", 0) + 1
        return state
    c = params.constants
    nxt, wtime = state.wall_next, state.wall_time
    if wtime is None or int(range_time_us) != wtime:
        nxt, wtime = 0, int(range_time_us)
    x, y, th = state.pos
    inc = int(float(params.extra["WALL_INC"]) * (c.HEADING_LSB_PER_TURN / (2.0 * math.pi)))
    wall = (params.extra["ARENA_XMAX"], params.extra["ARENA_YMAX"], params.extra["ARENA_XMIN"], params.extra["ARENA_YMIN"])
    i = nxt
    while i < len(range_mm):
        mm = int(range_mm[i])
        if not (c.RANGE_MIN_MM <= mm < c.RANGE_NO_ECHO):
            i += 1
            continue
        a = (state.head_lsb + ranger_lsb(c.RANGER_BEARING[i], c)) & 0xFFFF
        q = ((a + 0x2000) & 0xFFFF) >> 14
        off = ((a - (q << 14) + 32768) & 0xFFFF) - 32768
        if off > inc or off < -inc:
            i += 1
            continue
        sn, cs = math.sin(th), math.cos(th)
        mx, my = c.RANGER_X[i], c.RANGER_Y[i]
        mount = sn * mx + cs * my if q & 1 else cs * mx - sn * my
        dist = mm * (float(params.extra["RANGE_SCALE"]) * 0.001)
        implied = wall[q] - dist if q < 2 else wall[q] + dist
        innov = implied - ((y if q & 1 else x) + mount)
        accept = abs(innov) <= params.extra["WALL_GATE"]
        if accept:
            if q & 1:
                y += gain * innov
            else:
                x += gain * innov
        if coverage is not None:
            key = "wall.gate_accept" if accept else "wall.gate_reject"
            coverage[key] = coverage.get(key, 0) + 1
            coverage["wall.max_innovation_um"] = max(coverage.get("wall.max_innovation_um", 0), int(abs(innov) * 1e6))
        i += 1
        break
    else:
        if coverage is not None:
            coverage["wall.no_reading"] = coverage.get("wall.no_reading", 0) + 1
    # state._replace(pos=..., wall_next=i, wall_time=wtime), built directly (the fields before wall_next kept)
    return EstimatorState((x, y, th), *state[1:12], i, wtime)


def body_rate_from_wheels(w: Sequence[float], params: ControllerParams) -> float:
    """Body yaw rate r sum(J_i2 w_i) / (4 L^2) (step 4's third row; the firmware uses the gyro instead)."""
    L = params.lever
    return params.R_WHEEL * sum(J2[i] * L * w[i] for i in range(4)) / (4.0 * L * L)
