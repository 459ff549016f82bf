"""The robot profile runs what the robot can follow (plant/robot.toml [trajectory]) and sets its board settings
(params.toml [profiles.robot], the scenario's walls); the paper profile changes nothing."""
import pytest

from plant.errors import ConfigError
from plant.params import param_table
from plant.profiles import ROBOT_TOML, load_robot
from plant.scenarios import make
from plant.world import World, WorldConfig, profile_params, profile_scenario


def test_robot_profile_caps_the_cruise_and_an_explicit_speed_wins():
    caps = load_robot().trajectory
    assert caps.cruise_speed == 0.3 and caps.accel_limit == 0.2
    paper = profile_scenario(WorldConfig(scenario="rect"))
    assert paper == make("rect") and paper.cruise_speed == 0.5
    robot = profile_scenario(WorldConfig(scenario="rect", profile="robot"))
    assert (robot.cruise_speed, robot.accel_limit, robot.yaw_rate) == (0.3, 0.2, 0.5)
    # a slower scenario keeps its own speed; --cruise (a scenario override) wins over the cap
    assert profile_scenario(WorldConfig(scenario="field", profile="robot")).accel_limit == 0.2
    fast = profile_scenario(WorldConfig(scenario="rect", profile="robot", scenario_overrides={"cruise_speed": 0.5}))
    assert fast.cruise_speed == 0.5 and fast.accel_limit == 0.2
    # the world runs the capped trajectory: slower, so longer
    assert (World(WorldConfig(scenario="triangle", profile="robot")).trajectory.motion_s
            > 1.5 * World(WorldConfig(scenario="triangle")).trajectory.motion_s)


def test_profile_params_carry_the_fusion_and_the_scenarios_walls():
    assert profile_params("paper", scenario="field") == {}
    field = profile_params("robot", scenario="field")
    table = param_table().profile_values("robot")
    assert {k: field[k] for k in table} == table and table["WALL_GAIN"] > 0 and table["HEAD_TAU"] > 0
    assert (field["ARENA_XMIN"], field["ARENA_YMIN"], field["ARENA_XMAX"], field["ARENA_YMAX"]) == make("field").arena
    # the firmware's own speed of sound (an assumed 20 deg C), not the plant's 28 deg C air (issue 28: no oracle)
    assert field["RANGE_SCALE"] == pytest.approx((331.3 + 0.606 * 20.0) / 344.827586, rel=1e-6)
    rect = profile_params("robot", scenario="rect")
    assert rect["WALL_GAIN"] == 0.0 and "ARENA_XMAX" not in rect         # no walls, no correction
    assert rect["HEAD_TAU"] == table["HEAD_TAU"]


def test_a_robot_file_with_a_bad_speed_limit_is_refused(tmp_path):
    bad = tmp_path / "robot.toml"
    bad.write_text(ROBOT_TOML.read_text().replace("cruise_speed = 0.3", "cruise_speed = 0.0"))
    with pytest.raises(ConfigError, match=r"\[trajectory\] cruise_speed"):
        load_robot(bad)
    missing = tmp_path / "old.toml"
    missing.write_text(ROBOT_TOML.read_text().split("[trajectory]")[0])
    with pytest.raises(ConfigError, match=r"lacks the \[trajectory\] table"):
        load_robot(missing)


def test_the_firmware_speed_of_sound_does_not_follow_the_plant_air(tmp_path):
    """A warmer room (a copy of robot.toml at 35 deg C) leaves RANGE_SCALE as it is; the stated error is the
    ratio of the two speeds of sound: at 28 deg C the firmware reads a wall 1.39 % short."""
    warm = tmp_path / "robot.toml"
    warm.write_text(ROBOT_TOML.read_text().replace("temperature_c = 28.0", "temperature_c = 35.0"))
    assert load_robot(warm).ranger.temperature_c == 35.0
    assert profile_params("robot", str(warm), "field")["RANGE_SCALE"] == profile_params("robot", None, "field")["RANGE_SCALE"]
    r = load_robot().ranger
    scale = profile_params("robot", None, "field")["RANGE_SCALE"]
    err = scale * r.assumed_speed / r.sound_speed - 1.0          # firmware distance / true distance - 1
    assert err == pytest.approx((331.3 + 0.606 * 20.0) / (331.3 + 0.606 * 28.0) - 1.0, rel=1e-5)
    assert err == pytest.approx(-0.0139, abs=2e-4)
