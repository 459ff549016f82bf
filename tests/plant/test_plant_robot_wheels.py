"""Robot profile: wheels on the floor (stick-slip, traction limit, slip), payload momentum, J0."""
import dataclasses
import math

import pytest

from plant.params import RobotParams
from plant.profiles import load_robot
from plant.reference.motor import MotorModel, duty_for_torque
from plant.robot_body import body_params
from plant.robot_plant import GRAVITY, BodyCoeffs, RobotPlant
from plant.world import World, WorldConfig

PROF = load_robot()
BODY = body_params(PROF)          # Table 6's body (plant/robot.toml [body])


def _plant(prof=PROF, params=BODY):
    return RobotPlant(prof, params, (0.0, 0.0, 0.0), prof.physics.rate_hz)


def _duty_at_rest(torque, prof=PROF):
    p = _plant(prof)
    return duty_for_torque(torque, 0.0, p.v_bus, MotorModel.from_parts(prof.motor, prof.driver))


def test_a_wheel_at_rest_holds_below_breakaway_and_turns_above():
    brk = PROF.wheel_friction.breakaway_nm
    below, above = _plant(), _plant()
    d_lo, d_hi = _duty_at_rest(0.9 * brk), _duty_at_rest(1.3 * brk)
    for _ in range(100):                       # 1 s
        below.advance((d_lo,) * 4, 0.01)
        above.advance((d_hi,) * 4, 0.01)
    assert below.psi == [0.0] * 4 and below.body[:2] == (0.0, 0.0) and all(below.stuck)
    assert min(above.psi) > 0.1 and above.body[0] > 0.005 and not any(above.stuck)


def test_traction_is_limited_by_mu_times_the_normal_load_and_the_wheels_slip():
    slick = PROF.replace(traction=dataclasses.replace(PROF.traction, mu=0.05))
    p = _plant(slick)
    peak = 0.0
    for _ in range(100):
        v0 = p.body[3]
        p.advance((1.0,) * 4, 0.01)
        peak = max(peak, (p.body[3] - v0) / 0.01)
    # each roller pushes along its axis at 45 deg with at most mu N_i: forward, mu M g / sqrt(2) in all
    limit = 0.05 * GRAVITY / math.sqrt(2.0)
    assert peak <= limit * 1.0001
    assert peak > 0.95 * limit                        # and it reaches the limit
    rim = p.k.r * p.om[0]
    assert rim > p.body[3] + 10 * PROF.traction.slip_speed_mps and p.slip_time_s > 0.9   # spinning, beyond creep
    grip = _plant()
    for _ in range(100):
        grip.advance((1.0,) * 4, 0.01)
    assert grip.k.r * grip.om[0] == pytest.approx(grip.body[3], abs=0.01)   # normal floor: creep only


def test_odometry_from_wheel_angles_differs_from_motion_when_slipping():
    slick = PROF.replace(traction=dataclasses.replace(PROF.traction, mu=0.05))
    p = _plant(slick)
    for _ in range(100):
        p.advance((1.0,) * 4, 0.01)
    odo = p.k.r * sum(p.psi) / 4.0
    assert odo > 2.0 * p.body[0]


def test_normal_loads_carry_the_weight_and_shift_with_the_centre_of_mass():
    p = _plant(params=BODY.replace(l=0.05))
    n = p.normal_loads()
    W = p.k.Mt * GRAVITY
    assert sum(n) == pytest.approx(W)
    # wheels on the rectangle (+-a, +-b): the diagonal pair FR, RL share half the weight; with a > b the centre
    # at (c, c) leans on RL more than on FR: N_FR = W/4 + W c (1/(4a) - 1/(4b)) (Table 6 body: a = 0.335, b = 0.224)
    a, b, c = PROF.body.half_wheelbase_m, PROF.body.half_track_m, p.k.com
    assert n[1] + n[2] == pytest.approx(W / 2)
    assert n[1] == pytest.approx(W / 4 + W * c * (1 / (4 * a) - 1 / (4 * b)))
    assert n[0] > n[2] > n[1] > n[3]                           # COM towards front-left


def test_payload_landing_conserves_momentum_and_shifts_the_centre():
    p = _plant()
    p.body = (0.0, 0.0, 0.3, 0.4, 0.1, 0.2)
    h0 = p.k.momentum(0.3, p.body[3:6])
    heavy = BODY.replace(m_p=BODY.m_p + 3.0, l=(BODY.m_p * BODY.l + 3.0 * 0.1) / (BODY.m_p + 3.0))
    p.set_params(heavy, impulsive=True)
    assert p.k.momentum(0.3, p.body[3:6]) == pytest.approx(h0, abs=1e-12)
    assert math.hypot(p.body[3], p.body[4]) < math.hypot(0.4, 0.1)


def test_wheel_yaw_inertia_is_the_kinetic_energy_one():
    """Without the rotor, the wheels' yaw share is 4 m_w (a^2 + b^2) + 4 I_w (a + b)^2 / r^2 (Table 6's body:
    0.2598 + 0.2812 = 0.5411), not the paper-form 8 (m_w + I_w/r^2) d^2 sin^2(pi/4) = 0.3906 the controller holds.
    (Table 1's body on its circle gave 0.2125 against 0.15; tests/plant/test_robot_body.py checks the rectangle.)"""
    prof = PROF.replace(motor=dataclasses.replace(PROF.motor, rotor_inertia_kgm2=0.0))
    rp = BODY
    k = BodyCoeffs(rp, prof)
    J0 = k.Izz - (2 * rp.m_p * rp.l ** 2 + rp.I_p) + 4 * k.Is * k.L ** 2 / k.r ** 2
    a, b = 0.335, 0.224
    assert J0 == pytest.approx(4 * 0.4 * (a * a + b * b) + 4 * 0.4 * (0.75 * 0.065) ** 2 * (a + b) ** 2 / 0.065 ** 2)
    assert J0 == pytest.approx(0.5411, abs=1e-4) and rp.J0 == pytest.approx(0.3906, abs=1e-4)


def test_robot_world_at_rest_stays_put_and_the_paper_world_has_no_motors():
    w = World(WorldConfig(scenario="field", profile="robot", duration_s=1.0))
    pose = w.initial_pose()
    for _ in range(50):
        w.advance((0.02, -0.02, 0.02, -0.02))           # below break-away
    assert w.truth()["pose"] == pytest.approx(pose, abs=1e-12)
    paper = World(WorldConfig(scenario="field", duration_s=1.0))
    assert paper.profile is None and paper._robot is None and "profile" not in paper.metrics()
    with pytest.raises(Exception, match="robot profile"):
        paper.advance_duty((0.1, 0.1, 0.1, 0.1))


def test_world_takes_pwm_duties_directly_quantised_to_eight_bits():
    w = World(WorldConfig(scenario="field", profile="robot", duration_s=2.0))
    x0 = w.truth()["pose"][0]
    for _ in range(100):
        w.advance_duty((0.5, 0.5, 0.5, 0.5))
    t = w.truth()
    assert t["duty"] == (128 / 255,) * 4 and t["pose"][0] > x0 + 0.2
    assert 15.0 < t["battery_v"] < 16.4 and all(c > 0.0 for c in t["currents"])
    with pytest.raises(Exception, match="duties in"):
        w.advance_duty((1.5, 0.0, 0.0, 0.0))


def test_a_physics_rate_too_low_for_the_contact_is_refused():
    """Without the rotor's inertia the wheel-contact mode of Table 6's body is ~4000 1/s (Table 1's was ~1600):
    500 Hz would integrate it into spurious slip, so the plant refuses and names the rate to use."""
    light = PROF.replace(motor=dataclasses.replace(PROF.motor, rotor_inertia_kgm2=0.0))
    with pytest.raises(Exception, match=r"rate_hz >= \d+"):
        RobotPlant(light, BODY, (0.0, 0.0, 0.0), 500.0)
    RobotPlant(light, BODY, (0.0, 0.0, 0.0), 3000.0)
    with pytest.raises(Exception, match="too low"):
        RobotPlant(PROF, BODY, (0.0, 0.0, 0.0), 250.0)
