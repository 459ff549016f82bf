"""Sensor fusion in the estimator (PIPELINE.md 1.7 heading filter, 1.8 wall correction): the float32 firmware
core (host build) against the float64 reference on the robot profile's own sensors, and what each part is for:
the heading stays bounded under a drifting AHRS, the walls bound the position estimate's drift in the field."""
from __future__ import annotations

import math

import numpy as np
import pytest

from helpers.firmware import F3, U6, core_state, core_step

from plant.params import ControllerParams
from plant.profiles import load_robot
from plant.reference import Pipeline
from plant.sensors import encode_heading, wrap_pi
from plant.sim import controller_params_for
from plant.world import World, WorldConfig

FUSION_OFF = {"HEAD_TAU": 0.0, "HEAD_LATENCY": 0.0, "WALL_GAIN": 0.0}


def _set_all(core, params: ControllerParams) -> None:
    for name, value in params.as_dict().items():
        assert core.mh_set_param(name.encode(), float(value)) == 0, name


@pytest.fixture
def restore_defaults(core):
    yield
    _set_all(core, ControllerParams.from_toml())
    core.mh_set_battery(0)


def _field_run(core, n_steps: int, pose_offset=(0.0, 0.0), **changes):
    """The robot profile's field (AH2, 20 %) driven by the float64 reference; the host core is fed the very same
    frames and ranges. Returns per step (reference est, core est, true pose)."""
    cfg = WorldConfig(scenario="field", controller="ah2", profile="robot", seed=5)
    params = controller_params_for(cfg, ControllerParams.from_toml()).replace(**changes)
    _set_all(core, params)
    world = World(cfg, params.constants)
    pipe = Pipeline(params)
    x0, y0, th0 = world.initial_pose()
    pose0 = (x0 + pose_offset[0], y0 + pose_offset[1], th0)
    pipe.reset(pose0)
    core.mh_reset(F3(*pose0))
    ref_est, fw_est, truth = [], [], []
    for _ in range(n_steps):
        rng = world.ranges_due()
        if rng is not None:
            pipe.set_ranges(rng["time_us"], rng["range_mm"])
            core.mh_set_ranges(rng["time_us"], U6(*rng["range_mm"]))
        frame = world.sensor_frame()
        core.mh_set_battery(frame["battery_mv"])
        core_step(core, frame)
        torque, _ = pipe.step_torque(frame)
        ref_est.append(pipe.est.pos)
        fw_est.append(tuple(core_state(core)[0]))
        truth.append(tuple(world._s[:3]))
        world.actuate(torque, pipe.duty)
    return np.array(ref_est), np.array(fw_est), np.array(truth), params


def test_fused_estimator_matches_the_reference_in_the_field(core, restore_defaults):
    """20 s of the field with the robot profile's fusion on: heading filter and wall correction agree with the
    float64 reference to float32 rounding (pose within 1e-4 m, 1e-5 rad), and both parts demonstrably acted."""
    ref, fw, truth, params = _field_run(core, 2000)
    assert params.extra["WALL_GAIN"] > 0 and params.extra["HEAD_TAU"] > 0
    dpos = np.max(np.abs(ref[:, :2] - fw[:, :2]))
    dth = np.max(np.abs(ref[:, 2] - fw[:, 2]))
    print(f"fused estimator: worst position difference {dpos:.3g} m, heading {dth:.3g} rad")
    assert dpos <= 1e-4 and dth <= 1e-5
    # the same frames without fusion give another estimate: the comparison above covered the fused code
    ref0, _, _, _ = _field_run(core, 2000, **FUSION_OFF)
    assert np.max(np.abs(ref0[:, 2] - ref[:, 2])) > 1e-4                 # the heading filter moved theta
    assert np.max(np.abs(ref0[:, :2] - ref[:, :2])) > 1e-3               # the walls moved x, y


def test_wall_correction_bounds_the_position_estimate_in_the_field(core, restore_defaults):
    """An estimate started 0.15 m off (a drift already accumulated) is pulled onto the truth by the rangers
    against the arena's walls; without the correction the offset stays."""
    n = 1500                                        # 15 s
    # a firmware told the room's speed of sound (RANGE_SCALE calibrated to the plant's 28 deg C air) ...
    r = load_robot().ranger
    calibrated = r.sound_speed / r.assumed_speed
    ref, fw, truth, _ = _field_run(core, n, pose_offset=(0.15, -0.15), RANGE_SCALE=calibrated)
    err = np.hypot(ref[:, 0] - truth[:, 0], ref[:, 1] - truth[:, 1])
    err_fw = np.hypot(fw[:, 0] - truth[:, 0], fw[:, 1] - truth[:, 1])
    ref0, _, truth0, _ = _field_run(core, n, pose_offset=(0.15, -0.15), WALL_GAIN=0.0)
    err0 = np.hypot(ref0[:, 0] - truth0[:, 0], ref0[:, 1] - truth0[:, 1])
    print(f"estimate error after 15 s: {err[-1]:.4f} m with walls (firmware {err_fw[-1]:.4f}), {err0[-1]:.4f} m without")
    assert err[0] > 0.2 and err0[-1] > 0.15
    assert err[-1] < 0.03 and err_fw[-1] < 0.03
    assert np.max(err[n // 2:]) < 0.05
    # ... and the profile's own firmware (an assumed 20 deg C, no oracle): its walls read 1.39 % short, which
    # at the field's up to 2.5 m from a wall may bias the correction by up to 35 mm more (the stated error)
    ref1, _, truth1, _ = _field_run(core, n, pose_offset=(0.15, -0.15))
    err1 = np.hypot(ref1[:, 0] - truth1[:, 0], ref1[:, 1] - truth1[:, 1])
    stated = (1.0 - (331.3 + 0.606 * 20.0) / r.sound_speed) * 2.5
    print(f"uncalibrated: {err1[-1]:.4f} m after 15 s, {np.max(err1[n // 2:]):.4f} m worst in the second half")
    assert err1[-1] < 0.03 + stated and np.max(err1[n // 2:]) < 0.05 + stated


def _heading_frames(n: int, dt: float, params, bias_of_t, gyro_bias: float, latency_steps: int, seed: int):
    """A robot turning back and forth: the AHRS heading = truth + bias_of_t(t) (a drift the part cannot see)
    plus 0.05 deg noise, delayed by latency_steps; the gyro = the rate + a constant bias, to its LSB."""
    rng = np.random.default_rng(seed)
    c = params.constants
    th, frames, truth, hist = 0.0, [], [], []
    for k in range(n):
        t = k * dt
        w = 0.6 * math.sin(0.4 * t) + 0.3 * math.sin(1.7 * t)
        th += w * dt
        hist.append(th + bias_of_t(t))
        seen = hist[max(0, k - latency_steps)] + math.radians(0.05) * rng.standard_normal()
        frames.append(dict(time_us=int(round(t * 1e6)), desired_pos=(0.0, 0.0, th), desired_vel=(0.0, 0.0, w),
                           desired_acc=(0.0, 0.0, 0.0), enc=(0, 0, 0, 0), acc=(0, 0, 4096),
                           gyro_z=int(round(math.degrees(w + gyro_bias) * c.GYRO_LSB_PER_DPS)),
                           heading=encode_heading(seen, c)))
        truth.append(th)
    return frames, np.array(truth)


def _heading_errors(core, params, frames, truth):
    _set_all(core, params)
    core.mh_reset(F3(0.0, 0.0, 0.0))
    pipe = Pipeline(params)
    pipe.reset((0.0, 0.0, 0.0))
    fw, ref = [], []
    for f in frames:
        core_step(core, f)
        fw.append(core_state(core)[0][2])
        ref.append(pipe.step(f).est_pos[2])
    return np.array([wrap_pi(a - b) for a, b in zip(fw, truth)]), np.array([wrap_pi(a - b) for a, b in zip(ref, truth)])


def test_heading_stays_bounded_under_a_drifting_ahrs_bias(core, restore_defaults):
    """10 minutes with an AHRS whose heading wanders by up to 2 deg and a gyro biased by 0.05 deg/s: the fused
    heading's error stays within the AHRS's own wander (plus 0.2 deg) on both sides, where integrating the gyro
    alone (HEAD_TAU huge) drifts by 30 deg; and it removes most of the AHRS's 20 ms latency error."""
    base = ControllerParams.from_toml().replace(HEAD_TAU=0.5, HEAD_LATENCY=0.02)
    dt = 1.0 / base.CTRL_RATE
    n = 60_000
    wander = lambda t: math.radians(2.0) * math.sin(2 * math.pi * t / 300.0) * min(1.0, t / 100.0)  # noqa: E731
    frames, truth = _heading_frames(n, dt, base, wander, math.radians(0.05), 2, seed=7)
    bound = math.radians(2.0 + 0.2)
    fw, ref = _heading_errors(core, base, frames, truth)
    print(f"fused heading: worst error {math.degrees(np.max(np.abs(fw))):.3f} deg (reference "
          f"{math.degrees(np.max(np.abs(ref))):.3f}), firmware - reference {np.max(np.abs(fw - ref)):.2g} rad")
    assert np.max(np.abs(fw)) <= bound and np.max(np.abs(ref)) <= bound
    # float32 and float64 round the filter's offset to the same LSB except within rounding of a half: there the
    # output heading differs by one LSB (2 pi / 65536) on that step only
    lsb = base.constants.HEADING_RAD_PER_LSB
    diff = np.abs(fw - ref)
    assert np.max(diff) <= 1.01 * lsb and np.count_nonzero(diff > 1e-5) <= n // 1000, np.count_nonzero(diff > 1e-5)
    gyro_only, _ = _heading_errors(core, base.replace(HEAD_TAU=1000.0), frames, truth)
    assert np.max(np.abs(gyro_only)) > math.radians(10.0)
    # without the wander the error left is the AHRS's noise and latency: the filter takes out most of it
    frames, truth = _heading_frames(6000, dt, base, lambda t: 0.0, 0.0, 2, seed=8)
    fused, _ = _heading_errors(core, base, frames, truth)
    raw, _ = _heading_errors(core, base.replace(**FUSION_OFF), frames, truth)
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))  # noqa: E731
    print(f"no wander: heading RMS error {math.degrees(rms(fused)):.4f} deg fused, {math.degrees(rms(raw)):.4f} deg raw")
    assert rms(fused) < 0.5 * rms(raw)


def test_paper_profile_estimate_is_untouched_by_the_fusion_parameters(params):
    """The defaults switch fusion off: the reference's estimate equals the estimate with every fusion parameter
    at its default but the walls' arena moved (it is never read), bit for bit."""
    assert all(params.extra[k] == 0.0 for k in FUSION_OFF)
    pose0 = (1.0, 1.0, 0.2)
    rng = np.random.default_rng(4)
    moved = params.replace(ARENA_XMAX=2.0, ARENA_YMAX=2.0, WALL_GATE=4.0, RANGE_SCALE=1.5)
    a, b = Pipeline(params), Pipeline(moved)
    a.reset(pose0)
    b.reset(pose0)
    a.set_ranges(0, (300, 300, 300, 300, 300, 300))
    b.set_ranges(0, (300, 300, 300, 300, 300, 300))
    for k in range(200):
        f = dict(time_us=k * 10_000, desired_pos=(1.0, 1.0, 0.2), desired_vel=(0.0, 0.0, 0.0),
                 desired_acc=(0.0, 0.0, 0.0), enc=tuple(int(v) for v in rng.integers(0, 50, 4) * k),
                 acc=(0, 0, 4096), gyro_z=int(rng.integers(-100, 100)), heading=int(rng.integers(-300, 300)))
        assert a.step(f).est_pos == b.step(f).est_pos
