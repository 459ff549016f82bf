"""The hot-path rewrites equal the plain formulas bit for bit: the compiled RK4 period (plant.paper_kernel)
against RK4 stages written here from its derivs, cached trajectory lookup,
inlined IMU/encoder encoding, the controller's inlined errors/regressor, and step() vs step_torque()."""
import math
import random

import numpy as np
import pytest

from plant import dynamics as dyn
from plant import scenarios
from plant.params import ControllerParams, HilConstants, RobotParams
from plant.reference import Pipeline, allocation, controller
from plant.sensors import SensorConfig, SensorSuite, encode_imu, encoder_ticks, wrap_pi

CP = ControllerParams.from_toml()


def rk4_of_derivs(s, tau, k, h, n) -> tuple:
    """n classical RK4 steps in vector form on q = (pose, velocity, wheel angles), q' = (velocity, derivs):
    the oracle of the compiled period (elementwise float64, the same operations in the same order)."""
    def rate(q):
        a = dyn.derivs(q[2], q[3], q[4], q[5], *tau, k)
        return np.array((q[3], q[4], q[5], *a))

    q = np.array(s, dtype=float)
    hh, h6 = 0.5 * h, h / 6.0
    for _ in range(n):
        k1 = rate(q)
        k2 = rate(q + hh * k1)
        k3 = rate(q + hh * k2)
        k4 = rate(q + h * k3)
        q = q + h6 * (k1 + 2.0 * (k2 + k3) + k4)
    return tuple(float(v) for v in q)


def test_compiled_rk4_equals_rk4_stages_of_derivs_bit_for_bit():
    rnd = random.Random(3)
    for prm in (RobotParams(), RobotParams(m_p=3.72, l=0.024, I_p=0.04)):
        k = dyn.plant_coeffs(prm)
        for _ in range(2000):
            s = ([rnd.uniform(-5, 5) for _ in range(3)] + [rnd.uniform(-1, 1) * 10 ** rnd.uniform(-6, 0.5) for _ in range(3)]
                 + [rnd.uniform(-100, 100) for _ in range(4)])
            tau = [rnd.uniform(-30, 30) for _ in range(4)]
            n = rnd.choice((1, 2, 3))
            assert dyn.rk4_period(s, tau, k, 0.01 / n, n) == rk4_of_derivs(s, tau, k, 0.01 / n, n)


def test_rk4_without_friction_equals_the_stages_of_derivs():
    k = dyn.plant_coeffs(RobotParams(fric=0.0))
    s, tau = (0.1, 0.2, 0.3, 0.4, -0.2, 0.5, 1.0, 2.0, 3.0, 4.0), (1.0, -2.0, 0.5, 0.0)
    out = dyn.rk4_period(s, tau, k, 0.005, 2)
    assert out == rk4_of_derivs(s, tau, k, 0.005, 2) and out != s


def _bisect_sample(traj, t):
    """Trajectory.sample computed without the move cache (a fresh lookup every call)."""
    traj._last_move = 0
    return traj.sample(t)


@pytest.mark.parametrize("name", ["rect", "field"])
def test_cached_trajectory_lookup_equals_a_fresh_lookup_in_any_order(name):
    traj = scenarios.make(name).trajectory()
    fresh = scenarios.make(name).trajectory()
    rnd = random.Random(5)
    times = [i * 0.01 for i in range(0, int(traj.duration_s * 100) + 50, 7)]
    times += [rnd.uniform(-1.0, traj.duration_s + 1.0) for _ in range(500)] + traj.joins_s
    for t in times:                       # sequential, then random jumps back and forth, then exact joins
        assert traj.sample(t) == _bisect_sample(fresh, t)


def test_imu_and_encoders_equal_the_pure_encoders():
    c = HilConstants.from_toml()
    cfg = SensorConfig(noise=False, imu_bandwidth_hz=None)
    suite = SensorSuite(cfg, c, 1320.0, 100.0)
    rnd = random.Random(7)
    for _ in range(2000):
        ax, ay, th, w = rnd.uniform(-100, 100), rnd.uniform(-3, 3), rnd.uniform(-10, 10), rnd.uniform(-4, 4)
        body = (math.cos(th) * ax + math.sin(th) * ay, -math.sin(th) * ax + math.cos(th) * ay, c.GRAVITY)
        assert suite.imu((ax, ay), th, w) == encode_imu(body, w, th, c)
        psi = [rnd.uniform(-1e7, 1e7) for _ in range(4)]
        assert suite.encoders(psi) == [encoder_ticks(p, 1320.0) for p in psi]


def test_controller_inlined_errors_and_regressor_agree_with_the_helpers():
    rnd = random.Random(11)
    for mode in (0, 1):
        prm = CP.replace(CTRL_MODE=mode)
        for _ in range(500):
            p, v, pr, vr, ar = ([rnd.uniform(-4, 4) for _ in range(3)] for _ in range(5))
            lam = (rnd.uniform(2, 5), rnd.uniform(0, 0.2), rnd.uniform(0, 0.1))
            out = controller.tau_bar(p, v, pr, vr, ar, lam, prm)
            _, _, s, v_ref, a_ref = controller.errors(p, v, pr, vr, ar, prm.PD_RATIO)
            om = controller.regressor(p, v, v_ref, a_ref)
            assert out.s == s and out.omega == om
            kb = 1.0 / prm.BETA ** 2
            assert out.tau_bar == (prm.M0 * a_ref[0] + om[0][0] * lam[0] + om[0][1] * lam[1] - kb * s[0],
                                   prm.M0 * a_ref[1] + om[1][0] * lam[0] + om[1][1] * lam[1] - kb * s[1],
                                   prm.J0 * a_ref[2] + om[2][1] * lam[1] + om[2][2] * lam[2] - kb * s[2])


def test_min_norm_tau_equals_the_J_row_formula():
    rnd = random.Random(13)
    L = CP.lever
    for _ in range(1000):
        tb, th = [rnd.uniform(-50, 50) for _ in range(3)], rnd.uniform(-7, 7)
        t0, t1, t2 = tb[0] / 4.0, tb[1] / 4.0, tb[2] / (4.0 * L * L)
        b0, b1 = math.cos(th) * t0 + math.sin(th) * t1, -math.sin(th) * t0 + math.cos(th) * t1
        J1, J2 = (-1.0, 1.0, 1.0, -1.0), (-1.0, 1.0, -1.0, 1.0)
        assert allocation.min_norm_tau(tb, th, L) == tuple(b0 + J1[i] * b1 + J2[i] * L * t2 for i in range(4))


def test_step_and_step_torque_give_the_same_outputs():
    frames = [{"time_us": 10000 * i, "desired_pos": (0.01 * i, 0.0, 0.0), "desired_vel": (0.3, 0.1, 0.05), "desired_acc": (0.1, 0, 0),
               "enc": [3 * i, 2 * i, 4 * i, i], "acc": (0, 0, 4096), "gyro_z": 100, "heading": 5 * i} for i in range(50)]
    a, b = Pipeline(CP), Pipeline(CP)
    a.reset((0.0, 0.0, 0.0))
    b.reset((0.0, 0.0, 0.0))
    for f in frames:
        a.set_ranges(f["time_us"], [300, 65535, 65535, 65535, 65535, 65535])
        b.set_ranges(f["time_us"], [300, 65535, 65535, 65535, 65535, 65535])
        out = a.step(f)
        torque, status = b.step_torque(f)
        assert (out.torque, out.status, out.est_pos, out.est_vel, out.lambda_hat, out.tau_bar, out.s) == \
            (torque, status, b.est.pos, b.est.vel, b.lambda_hat, b.tau_bar, b.s)
    assert out.status & 4 and out.lambda_hat != CP.lam0     # the guard acted and AH2 adapted: a real comparison
