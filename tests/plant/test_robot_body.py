"""Table 6's body: its mass and inertia from the parts, the wheels on the chassis rectangle, and the body's
equations (plant.robot_body, integrated by plant.robot_kernel) checked as the paper-form model is: energy with
no input, the Lagrangian identities, and an independent Newton-Euler computation."""
import dataclasses
import math

import numpy as np
import pytest

from plant import robot_kernel
from plant.errors import ConfigError
from plant.params import param_table
from plant.profiles import load_robot
from plant.robot_body import G_b, K_b, body_accel, body_params, body_summary, derive, mecanum_rows
from plant.robot_plant import BodyCoeffs, RobotPlant

PROF = load_robot()
BM = derive(PROF.body)
A, B = PROF.body.half_wheelbase_m, PROF.body.half_track_m
SIGMA = (-1.0, 1.0, 1.0, -1.0)                       # the rollers' sign of v_y in r psi' (X layout, FL FR RL RR)
POS = ((A, B), (A, -B), (-A, B), (-A, -B))


def test_the_body_adds_up_from_table_6_and_the_stated_parts():
    """Written out by hand from robot.toml's [body]: 8.4 + 4 x 0.2 + 0.55 + 0.2 + 0.25 = 10.2 kg platform,
    11.8 kg with the wheels; plate 8.4 (0.8^2 + 0.388^2) / 12, motors at (+-0.335, +-0.174), battery at (0.1, 0.1)."""
    assert BM.m_p == pytest.approx(10.2) and BM.mass_total == pytest.approx(11.8)
    assert BM.com_x == BM.com_y == pytest.approx(0.55 * 0.10 / 10.2)
    i_q = 8.4 * (0.64 + 0.388 ** 2) / 12 + 0.8 * (0.335 ** 2 + 0.174 ** 2) + 0.55 * 0.02
    assert BM.I_q == pytest.approx(i_q, rel=1e-12) and i_q == pytest.approx(0.67838, abs=1e-5)
    assert BM.I_p == pytest.approx(i_q - 10.2 * 2 * BM.l ** 2)
    assert BM.r == 0.065 and BM.I_w == pytest.approx(0.4 * (0.75 * 0.065) ** 2)
    assert 11.0 < BM.mass_total < 12.5                     # the "about 11-12 kg"


def test_a_centre_of_mass_off_the_diagonal_is_refused(monkeypatch):
    """The fields place the parts symmetrically; a part off the diagonal (here 0.5 kg at (0.2, 0)) moves the
    centre off it, which the paper-form model and the controller's Lambda cannot represent: refused."""
    import plant.robot_body as rb
    orig = rb.point_masses
    monkeypatch.setattr(rb, "point_masses", lambda b: orig(b) + [(0.5, 0.2, 0.0)])
    with pytest.raises(ConfigError, match="off the body diagonal"):
        derive(PROF.body)


def test_the_controller_nominal_parameters_follow_from_the_body():
    """params.toml [profiles.robot] against plant.robot_body (to the digits written there)."""
    v = param_table().profile_values("robot")
    assert v["R_WHEEL"] == pytest.approx(BM.r, rel=1e-9)
    lever = 2.0 * v["D_CENTER"] * math.sin(math.pi / 4 - v["PHI"])
    assert lever == pytest.approx(A + B, rel=1e-6)
    assert v["M_WHEEL"] == pytest.approx(BM.m_w) and v["I_WHEEL"] == pytest.approx(BM.I_w, rel=1e-6)
    lam = body_params(PROF).lam
    assert (v["LAM0_1"], v["LAM0_2"], v["LAM0_3"]) == pytest.approx(lam, rel=1e-6)
    assert v["FRIC"] == pytest.approx(PROF.wheel_friction.coulomb_nm / BM.r, rel=1e-6)


def test_the_body_summary_names_wheelbase_and_track():
    s = body_summary(PROF, body_params(PROF))
    assert s == pytest.approx({"wheel_radius_m": 0.065, "mass_total_kg": 11.8, "wheelbase_m": 0.67, "track_m": 0.448})
    paper = body_summary(None, dataclasses.replace(body_params(PROF), r=0.05, d=0.25, m_p=3.1, m_w=0.35))
    assert paper == pytest.approx({"wheel_radius_m": 0.05, "mass_total_kg": 4.5, "wheelbase_m": 0.25 * 2 ** 0.5,
                                   "track_m": 0.25 * 2 ** 0.5})


def test_the_mecanum_rows_are_the_rollers_rolling_speed_at_each_contact_point():
    """Independent: each wheel's contact point moves at (v_x - w y_i, v_y + w x_i); a 45 deg roller rolls at
    v_x + sigma_i v_y. Only a + b enters, and the kernel uses the same sum."""
    rng = np.random.default_rng(1)
    J = mecanum_rows(A, B)
    for _ in range(20):
        v = rng.normal(size=3)
        want = [(v[0] - v[2] * y) + s * (v[1] + v[2] * x) for (x, y), s in zip(POS, SIGMA)]
        assert J @ v == pytest.approx(want, abs=1e-12)
        kern = [v[0] + robot_kernel.J1[i] * v[1] + robot_kernel.J2[i] * (A + B) * v[2] for i in range(4)]
        assert kern == pytest.approx(want, abs=1e-12)
    assert BodyCoeffs(body_params(PROF), PROF).L == pytest.approx(A + B)


def _kinetic_from_parts(th, v, m_p, l, I_p, m_w):
    """1/2 m_p |v_c|^2 + 1/2 I_p w^2 + sum 1/2 m_w |v_i|^2, each part's world velocity from its position."""
    c, s = math.cos(th), math.sin(th)
    def vel(px, py):
        return (v[0] - v[2] * (s * px + c * py), v[1] + v[2] * (c * px - s * py))
    vc = vel(l, l)
    t = 0.5 * m_p * (vc[0] ** 2 + vc[1] ** 2) + 0.5 * I_p * v[2] ** 2
    for x, y in POS:
        vi = vel(x, y)
        t += 0.5 * m_w * (vi[0] ** 2 + vi[1] ** 2)
    return t


def test_the_inertia_matrix_is_the_kinetic_energy_of_the_parts():
    rng = np.random.default_rng(2)
    for _ in range(20):
        th, v = rng.uniform(-4, 4), rng.normal(size=3)
        G = G_b(th, BM.m_p, BM.l, BM.I_p, BM.m_w, A, B)
        assert np.allclose(G, G.T) and np.all(np.linalg.eigvalsh(G) > 0)
        assert 0.5 * v @ G @ v == pytest.approx(_kinetic_from_parts(th, v, BM.m_p, BM.l, BM.I_p, BM.m_w), rel=1e-12)


def test_lagrangian_identities_of_the_rectangle_body():
    """K_b p' equals the Christoffel (Coriolis) term of G_b; G_b' - 2 K_b is skew along any motion."""
    rng = np.random.default_rng(3)
    args = (BM.m_p, BM.l, BM.I_p, BM.m_w, A, B)
    h = 1e-6
    for _ in range(10):
        th, v = rng.uniform(-4, 4), rng.normal(size=3)
        dG = (G_b(th + h, *args) - G_b(th - h, *args)) / (2 * h)        # G depends on theta only
        dGk = [np.zeros((3, 3)), np.zeros((3, 3)), dG]
        cor = np.array([sum(0.5 * (dGk[kk][i, j] + dGk[j][i, kk] - dGk[i][j, kk]) * v[j] * v[kk]
                            for j in range(3) for kk in range(3)) for i in range(3)])
        K = K_b(th, v[2], BM.m_p, BM.l)
        assert K @ v == pytest.approx(cor, abs=1e-7)
        S = dG * v[2] - 2 * K
        assert np.allclose(S + S.T, 0.0, atol=1e-7)


def test_newton_euler_gives_the_same_accelerations():
    """Independent: forces f_i (1, sigma_i) in the body frame at the wheels; the system's centre accelerates at
    sum F / M, turns at (sum of moments about it) / I; Q's acceleration follows from the rigid-body relation."""
    rng = np.random.default_rng(4)
    Mt = BM.m_p + 4 * BM.m_w
    com = BM.m_p * BM.l / Mt
    izz_q = BM.I_p + 2 * BM.m_p * BM.l ** 2 + 4 * BM.m_w * (A * A + B * B)
    i_cm = izz_q - Mt * 2 * com * com
    for _ in range(20):
        th, v, f = rng.uniform(-4, 4), rng.normal(size=3), rng.normal(size=4)
        c, s = math.cos(th), math.sin(th)
        Fb = np.array([[f[i], SIGMA[i] * f[i]] for i in range(4)])
        Fx, Fy = Fb[:, 0].sum(), Fb[:, 1].sum()
        moment = sum((x - com) * fb[1] - (y - com) * fb[0] for (x, y), fb in zip(POS, Fb))
        alpha = moment / i_cm
        acm_b = np.array([Fx, Fy]) / Mt
        acm = np.array([c * acm_b[0] - s * acm_b[1], s * acm_b[0] + c * acm_b[1]])
        rho = np.array([c * com - s * com, s * com + c * com])          # Q -> system centre, world
        aq = acm - alpha * np.array([-rho[1], rho[0]]) + v[2] ** 2 * rho
        got = body_accel(th, v, f, BM.m_p, BM.l, BM.I_p, BM.m_w, A, B)
        assert got == pytest.approx([aq[0], aq[1], alpha], rel=1e-9, abs=1e-12)


def test_the_compiled_kernel_integrates_these_equations():
    """robot_kernel._deriv's body accelerations for given contact forces against body_accel."""
    params = body_params(PROF)
    k = BodyCoeffs(params, PROF)
    C = robot_kernel.constants(k, robot_kernel.profile_constants(PROF, 9.80665))
    mc = robot_kernel._mc(C)
    rng = np.random.default_rng(5)
    for _ in range(10):
        th, v = rng.uniform(-4, 4), rng.normal(size=3)
        om = rng.normal(size=4) * 5
        fmax = np.abs(rng.normal(size=4)) * 10
        dom, f = np.zeros(4), np.zeros(4)
        acc = robot_kernel._deriv(C, mc, th, v[0], v[1], v[2], om, np.zeros(4), 16.0, fmax,
                                  np.zeros(4, dtype=np.bool_), dom, f)
        want = body_accel(th, v, f, params.m_p, params.l, params.I_p, params.m_w, A, B)
        assert acc == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_the_body_keeps_its_energy_with_no_input():
    """No contact (mu = 0) and no motor: the plant's RK4 keeps 1/2 p'^T G_b p' of a spinning, sliding body."""
    free = PROF.replace(traction=dataclasses.replace(PROF.traction, mu=0.0))
    params = body_params(PROF)
    p = RobotPlant(free, params, (0.0, 0.0, 0.0), PROF.physics.rate_hz)
    p.body = (0.0, 0.0, 0.3, 0.4, -0.2, 1.5)
    G0 = G_b(0.3, params.m_p, params.l, params.I_p, params.m_w, A, B)
    v0 = np.array(p.body[3:6])
    e0 = 0.5 * v0 @ G0 @ v0
    for _ in range(500):                                 # 5 s, 7 turns
        p.advance((0.0,) * 4, 0.01)
    th, v = p.body[2], np.array(p.body[3:6])
    e1 = 0.5 * v @ G_b(th, params.m_p, params.l, params.I_p, params.m_w, A, B) @ v
    assert abs(th - 0.3) > 5.0 and e1 == pytest.approx(e0, rel=1e-9)


def test_normal_loads_of_the_rectangle_balance_weight_and_moments():
    params = body_params(PROF).replace(l=0.03)
    p = RobotPlant(PROF, params, (0.0, 0.0, 0.0), PROF.physics.rate_hz)
    p.acc_body = (0.4, -0.3)
    n = p.normal_loads()
    W, h = p.k.Mt * 9.80665, PROF.traction.cog_height_m
    assert sum(n) == pytest.approx(W)
    assert sum(ni * x for ni, (x, _) in zip(n, POS)) == pytest.approx(W * p.k.com - p.k.Mt * 0.4 * h)
    assert sum(ni * y for ni, (_, y) in zip(n, POS)) == pytest.approx(W * p.k.com + p.k.Mt * 0.3 * h)
