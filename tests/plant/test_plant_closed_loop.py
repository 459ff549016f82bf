"""Closed loop: World API, AH2 beats H2 under a 20 % constant offset, field guard and metrics, CLI."""
import json
import math

import pytest

from hil.cli import sim as cli_sim
from plant.errors import ConfigError
from plant.params import ControllerParams
from plant.sim import run_closed_loop
from plant.world import World, WorldConfig

CP = ControllerParams.from_toml()


def test_ah2_rms_error_at_most_a_third_of_h2_on_short_rect():
    res = {c: run_closed_loop(WorldConfig(scenario="rect", controller=c, uncertainty=0.2, variation="const",
                                          duration_s=60.0), CP) for c in ("h2", "ah2")}
    h2, ah2 = (res[c].metrics["rms_position_error_m"] for c in ("h2", "ah2"))
    assert ah2 <= h2 / 3.0, (h2, ah2)
    assert res["h2"].lambda_hat[-1].tolist() == list(CP.lam0)
    assert res["ah2"].lambda_hat[-1][0] > CP.LAM0_1          # moved toward the heavier true m_p


def test_world_api_and_metrics_keys():
    w = World(WorldConfig(scenario="rect", duration_s=0.05))
    assert w.initial_pose() == (1.0, 5.0, 0.0) and w.time_us == 0 and not w.done
    for _ in range(5):
        w.sensor_frame()
        w.advance((0.1, 0.1, 0.1, 0.1))
    assert w.done and w.time_us == 50000
    t = w.truth()
    assert t["vel"][0] > 0 and set(t) >= {"t", "pose", "vel", "params", "wheel_rates"}
    m = w.metrics()
    for key in ("rms_position_error_m", "max_position_error_m", "rms_heading_error_deg", "energy_tau2",
                "final_position_error_m", "boundary_contacts", "sim_s"):
        assert key in m
    assert m["energy_tau2"] == pytest.approx(4 * 0.01 * 0.05)
    with pytest.raises(ConfigError, match="4 wheel torques"):
        w.advance((0, 0, 0))
    with pytest.raises(ConfigError, match="whole multiple"):
        WorldConfig(physics_rate_hz=150.0)


def test_field_run_guard_acts_without_contact():
    r = run_closed_loop(WorldConfig(scenario="field", controller="ah2", uncertainty=0.0, variation="step",
                                    duration_s=40.0), CP)
    assert (r.status & 4).any()                     # BOUNDARY bit seen near the x = 5 wall
    assert r.metrics["boundary_contacts"] == 0
    assert r.true_lambda[-1][0] == pytest.approx(3.1 + 3.0)   # payload step happened


def test_boundary_contact_counted_when_driven_into_wall():
    w = World(WorldConfig(scenario="field", sensor_noise=False, duration_s=20.0))
    while not w.done:
        w.advance((-1.0, -1.0, -1.0, -1.0))            # full reverse into the x = 0 wall, no collision physics
    assert w.metrics()["boundary_contacts"] == 1


def test_cli_json_and_argument_errors(capsys):
    import argparse
    p = argparse.ArgumentParser()
    cli_sim.add_arguments(p)
    assert cli_sim.run(p.parse_args(["--profile", "paper", "--scenario", "triangle", "--controller", "h2", "--duration", "2",
                                     "--json"])) == 0
    obj = json.loads(capsys.readouterr().out)
    assert set(obj) == set(cli_sim.JSON_KEYS) | {cli_sim.BODY_JSON_KEY} and obj["sim_s"] == pytest.approx(2.0)
    assert cli_sim.run(p.parse_args(["--scenario", "moon"])) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "rect, triangle, field" in err
    assert cli_sim.run(p.parse_args(["--param", "BETA=99", "--duration", "1"])) == 2
