"""The robot profile's ideal limit (issue 28 item 5): every non-ideality switched off, the robot profile runs the
paper profile's closed loop on Table 6's body; each switch alone changes the run; what ran is named.

The tolerance of the ideal limit is zero (equal bits): with every switch off the robot side integrates the paper's
equations (plant.dynamics.rk4_period at the world's physics rate) for the body plant.robot_body derives, applies
the torques clipped at the same tau_max, reads the paper profile's sensors with the same seed, and the board gets
the same parameters (the body's of [profiles.robot], nothing of its tuning), so any difference at all is a
non-ideality that leaks through its switch.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from plant.errors import ConfigError
from plant.params import ControllerParams, param_table
from plant.profiles import load_robot
from plant.robot_body import body_params
from plant.robot_ideal import BODY_PARAM_KEYS, NONIDEALITIES, ideal_text, parse_ideal
from plant.robot_kernel import motor_torque, profile_constants, torque_source_constants
from plant.robot_tied import TiedDrive
from plant.sim import run_closed_loop
from plant.world import World, WorldConfig, profile_params

ALL = tuple(NONIDEALITIES)


def test_the_switches_parse_from_one_list():
    assert parse_ideal("all") == ALL == ("motor", "traction", "friction", "rotor", "sensors", "gains")
    assert parse_ideal("all,-traction") == ("motor", "friction", "rotor", "sensors", "gains")
    assert parse_ideal("gains, motor") == ("motor", "gains")          # NONIDEALITIES order, spaces allowed
    assert parse_ideal(None) == parse_ideal("") == parse_ideal("none") == ()
    assert ideal_text(ALL) == "all" and ideal_text(()) == "none" and ideal_text(("gains", "motor")) == "motor,gains"
    with pytest.raises(ConfigError, match="unknown non-ideality 'slip'"):
        parse_ideal("motor,slip")
    with pytest.raises(ConfigError, match="needs the robot profile"):
        WorldConfig(ideal=("motor",))


def test_ideal_gains_leave_the_board_only_the_body():
    full = profile_params("robot", scenario="field")
    paper_gains = profile_params("robot", scenario="field", ideal=("gains",))
    assert set(paper_gains) == {"ENC_CPR", *BODY_PARAM_KEYS}
    assert all(paper_gains[k] == full[k] for k in paper_gains)
    assert "BETA" in full and "ARENA_XMIN" in full             # the tuning and the walls the gains switch drops
    assert set(profile_params("robot", scenario="field", ideal=ALL)) == set(BODY_PARAM_KEYS)


def _paper_on_the_robot_body(controller: str, scenario: str, duration: float, seed: int):
    """The paper profile's run on Table 6's body, on the trajectory the robot profile runs (its speed caps)."""
    robot_cfg = WorldConfig(scenario=scenario, controller=controller, profile="robot", ideal=ALL, seed=seed,
                            duration_s=duration)
    sc = World(robot_cfg).scenario
    caps = {k: getattr(sc, k) for k in load_robot().trajectory.caps()}
    body = {k: v for k, v in param_table().profile_values("robot").items() if k in BODY_PARAM_KEYS}
    paper = run_closed_loop(WorldConfig(scenario=scenario, controller=controller, robot=body_params(load_robot()),
                                        seed=seed, duration_s=duration, scenario_overrides=caps),
                            ControllerParams.from_toml(**body))
    return robot_cfg, paper


@pytest.mark.parametrize("controller", ["h2", "ah2"])
def test_everything_ideal_is_the_paper_profile_on_the_same_body(controller):
    # field: walls, rangers and the payload's arena; sensor noise on, 20 % parameter offset (the defaults)
    robot_cfg, paper = _paper_on_the_robot_body(controller, "field", 6.0, seed=3)
    ideal = run_closed_loop(robot_cfg, ControllerParams.from_toml())
    assert ideal.metrics["ideal"] == "all" and len(paper.t) == len(ideal.t) == 600
    assert paper.metrics["rms_position_error_m"] > 0.0 and np.ptp(paper.pose[:, 0]) > 0.5   # it moved, it tracked
    for name in ("pose", "torques", "est_pose", "lambda_hat", "true_lambda"):
        assert np.array_equal(getattr(paper, name), getattr(ideal, name)), name       # tolerance 0 (docstring)
    for key in ("rms_position_error_m", "final_position_error_m", "energy_tau2", "rms_odometry_error_m"):
        assert ideal.metrics[key] == paper.metrics[key], key


def test_each_non_ideality_alone_changes_the_run():
    # each switch turned back on alone, from the ideal limit: the run is no longer the paper's (rect, 5 s)
    base = run_closed_loop(WorldConfig(scenario="rect", controller="ah2", profile="robot", ideal=ALL, duration_s=5.0),
                           ControllerParams.from_toml())
    moved = {}
    for name in ALL:
        cfg = WorldConfig(scenario="rect", controller="ah2", profile="robot", ideal=parse_ideal(f"all,-{name}"),
                          duration_s=5.0)
        r = run_closed_loop(cfg, ControllerParams.from_toml())
        assert r.metrics["ideal"] == ideal_text(cfg.ideal) and name not in r.metrics["ideal"]
        moved[name] = float(np.max(np.abs(r.pose[:, :2] - base.pose[:, :2])))
    assert all(v > 1e-4 for v in moved.values()), moved          # each moves the robot by more than 0.1 mm
    assert all(math.isfinite(v) and v < 1.0 for v in moved.values()), moved


def test_the_torque_source_gives_the_torque_asked():
    fixed = torque_source_constants(profile_constants(load_robot(), 9.80665))
    mc = tuple(fixed[8:15])                                      # C_RES .. C_ILIM
    for d in (-1.4, -0.3, 0.0, 0.02, 1.2):
        for om in (-8.0, 0.0, 3.0):
            assert motor_torque(d, om, 1.0, mc) == d


def test_tied_wheels_on_the_gearmotors_reach_the_speed_their_friction_allows():
    # traction ideal, motor and friction not: full duty on all four wheels drives the body straight ahead; at steady
    # speed the motor's torque eta Kt I, I = (V - v_drop_0 - Ke w) / (R + r_drop), meets Coulomb + viscous friction
    prof = load_robot()
    p = body_params(prof)
    drive = TiedDrive(prof, p, (0.0, 0.0, 0.0), 200.0, torque_source=False, paper_friction=False)
    for _ in range(600):                                         # 6 s: ~40 mechanical time constants
        drive.advance((1.0, 1.0, 1.0, 1.0), 0.01)
    m, drv, wf = prof.motor, prof.driver, prof.wheel_friction
    v = drive.v_bus
    eta, kt, ke, R = m.gear_efficiency, m.kt, m.ke, m.resistance + drv.r_drop
    w_ss = (eta * kt * (v - drv.v_drop_0) / R - wf.coulomb_nm) / (eta * kt * ke / R + wf.viscous_nms)
    om = drive.om
    assert all(o == pytest.approx(w_ss, rel=2e-3) for o in om), (om, w_ss)
    # straight ahead (the platform's offset centre turns it by a little while it accelerates), no yaw left
    assert math.hypot(drive.body[3], drive.body[4]) == pytest.approx(w_ss * p.r, rel=2e-3) and abs(drive.body[5]) < 1e-6
    assert drive.energy_j > 0.0 and drive.soc < prof.battery.soc_start


def _hil(*args):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True, timeout=600)


def test_hil_sim_ideal_names_what_ran_and_refuses_bad_input():
    r = _hil("sim", "--profile", "robot", "--ideal", "all,-gains", "--controller", "h2", "--duration", "1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["ideal"] == "motor,traction,friction,rotor,sensors" and out["electrical_energy_j"] is None
    assert out["encoder_edges_lost"] is None                      # the parts' sensors did not run
    bad = _hil("sim", "--profile", "robot", "--ideal", "wheels", "--duration", "1")
    assert bad.returncode == 2 and "unknown non-ideality 'wheels'" in bad.stderr and len(bad.stderr.splitlines()) == 1
    paper = _hil("sim", "--profile", "paper", "--ideal", "--duration", "1")   # hil.settings: robot is the default
    assert paper.returncode == 2 and "--ideal needs --profile robot" in paper.stderr
