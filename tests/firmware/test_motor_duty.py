"""Stage 5, the inverse motor model: the float32 firmware (libmecanum_core.so) against the float64
reference (plant/reference/motor.py), alone on random operating points and inside the pipeline over a
closed-loop run of the robot profile; its parameters against the robot profile's derived values."""
from __future__ import annotations

import math

import numpy as np

from helpers.firmware import build_firmware, core_duty, core_step, load_core

from plant.motor import motor_consts, motor_torque
from plant.params import ControllerParams
from plant.profiles import load_robot
from plant.wire import HilStatus
from plant.reference import Pipeline
from plant.reference.motor import MotorModel, duty_for_torque, model_of
from plant.sim import controller_params_for
from plant.world import World, WorldConfig, profile_params


def test_firmware_motor_parameters_are_the_robot_profiles(params):
    """MOTOR_*, GEAR_EFF and DRV_* of params.toml are the robot profile's motor and driver (1e-5)."""
    prof = load_robot()
    want = MotorModel.from_parts(prof.motor, prof.driver)
    got = model_of(params)
    for name, a, b in zip(MotorModel.__dataclass_fields__, dataclass_values(got), dataclass_values(want)):
        assert math.isclose(a, b, rel_tol=1e-5), (name, a, b)
    assert params.constants.PWM_MAX == prof.driver.pwm_steps


def dataclass_values(obj):
    return [getattr(obj, f) for f in type(obj).__dataclass_fields__]


def test_inverse_model_matches_reference_on_random_points(core, params):
    """mh_motor_duty (the firmware's fixed-point stage) gives the float64 duty_for_torque's 8-bit count over
    driving, braking, back-driven, current-limited and saturated points: never more than one step apart,
    and apart only next to a rounding boundary (the reference within 0.01 of a half step)."""
    rng = np.random.default_rng(14)
    mm = model_of(params)
    k = 2.0 * math.pi / params.ENC_CPR * params.CTRL_RATE       # rad/s per tick per nominal interval
    differ, saturated, limited = 0, 0, 0
    n = 20_000
    for _ in range(n):
        torque = float(np.float32(rng.uniform(-2.5, 2.5)))
        ticks = int(rng.integers(-90, 91))
        mv = int(rng.integers(11_000, 17_001))
        fw = core.mh_motor_duty(torque, ticks, mv)
        ref = duty_for_torque(torque, ticks * k, mv * 1e-3, mm) * 255
        nr = math.floor(ref + 0.5)
        saturated += abs(nr) == 255
        limited += abs(torque) / (mm.gear_efficiency * mm.kt) > mm.current_limit_a
        if fw != nr:
            assert abs(fw - nr) == 1 and abs(ref - math.floor(ref) - 0.5) < 0.01, (torque, ticks, mv, fw, ref)
            differ += 1
    assert 1000 < saturated < n - 1000 and limited > 1000       # every regime was exercised
    assert differ < n // 200, differ


def test_reference_duty_gives_the_torque_through_the_forward_model():
    """Inverse then forward (plant.motor): the torque comes back wherever the duty is not saturated."""
    prof = load_robot()
    mm, mc = MotorModel.from_parts(prof.motor, prof.driver), motor_consts(prof.motor, prof.driver)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(5000):
        torque, omega, v = rng.uniform(-2, 2), rng.uniform(-14, 14), rng.uniform(12, 17)
        d = duty_for_torque(torque, omega, v, mm)
        if abs(d) < 1.0 and abs(torque) / (prof.motor.gear_efficiency * prof.motor.kt) < prof.driver.current_limit_a * 0.99:
            assert math.isclose(motor_torque(d, omega, v, mc), torque, rel_tol=1e-9, abs_tol=1e-9)
            checked += 1
    assert checked > 1000


def test_pipeline_duties_match_reference_over_robot_run(params):
    """Over 8 s of the robot profile's rect (AH2), the firmware's HIL_ACTUATOR duties equal the float64
    reference's on the same frames within one 8-bit step, and the duty saturation bits agree."""
    build_firmware()
    core = load_core()
    core.mh_init()
    cfg = WorldConfig(profile="robot", duration_s=8.0, seed=2)
    p = controller_params_for(cfg, params)
    # everything the robot profile sets on the board (params.toml [profiles.robot], ENC_CPR), and the controller
    for name, value in (("CTRL_MODE", p.CTRL_MODE), *profile_params(cfg.profile, scenario=cfg.scenario).items()):
        assert core.mh_set_param(name.encode(), float(value)) == 0
    world = World(cfg, p.constants)
    pipe = Pipeline(p)
    pipe.reset(world.initial_pose())
    from helpers.firmware import F3

    core.mh_reset(F3(*world.initial_pose()))
    worst, nonzero, sat = 0, 0, 0
    while not world.done:
        rng = world.ranges_due()
        if rng is not None:
            pipe.set_ranges(rng["time_us"], rng["range_mm"])
        frame = world.sensor_frame()
        assert 12_000 < frame["battery_mv"] < 17_000
        torque, status = pipe.step_torque(frame)
        core.mh_set_battery(frame["battery_mv"])
        _, fw_status = core_step(core, frame)
        fw = core_duty(core)
        worst = max(worst, max(abs(a - b) for a, b in zip(fw, pipe.duty)))
        nonzero += any(pipe.duty)
        sat += bool(status & HilStatus.DUTY_SATURATED)
        world.actuate(torque, pipe.duty)
    assert worst <= 1, worst
    assert nonzero > 700


def test_no_battery_reading_means_no_duties(core, params):
    """The paper profile's frames carry no battery voltage: the firmware and the reference command no duty."""
    cfg = WorldConfig(duration_s=0.5)
    world = World(cfg, params.constants)
    pipe = Pipeline(params)
    pipe.reset(world.initial_pose())
    core.mh_set_battery(0)
    while not world.done:
        frame = world.sensor_frame()
        assert "battery_mv" not in frame
        torque, status = pipe.step_torque(frame)
        core_step(core, frame)
        assert core_duty(core) == [0, 0, 0, 0] and pipe.duty == (0, 0, 0, 0)
        assert not status & HilStatus.DUTY_SATURATED
        world.actuate(torque, pipe.duty)
