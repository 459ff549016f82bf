"""hil sim --profile: the robot profile's figures next to the paper's, the encoder CPR it implies."""
import argparse
import json

import pytest

from hil.cli import sim as cli_sim
from plant.errors import ConfigError
from plant.params import param_table
from plant.world import WorldConfig, effective_cpr


def _run(argv, capsys):
    p = argparse.ArgumentParser()
    cli_sim.add_arguments(p)
    rc = cli_sim.run(p.parse_args(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_robot_profile_prints_its_figures_and_the_paper_profile_keeps_its_keys(capsys):
    rc, out, _ = _run(["--profile", "robot", "--scenario", "field", "--controller", "ah2", "--duration", "1", "--json"], capsys)
    obj = json.loads(out)
    assert rc == 0 and set(obj) == set(cli_sim.JSON_KEYS) | set(cli_sim.ROBOT_JSON_KEYS) | {cli_sim.BODY_JSON_KEY}
    assert obj["profile"] == "robot"
    # Table 6's body (plant/robot.toml [body]): 13 cm wheels, 11.8 kg, wheels at (+-0.335, +-0.224) m
    assert obj["body"] == pytest.approx({"wheel_radius_m": 0.065, "mass_total_kg": 11.8, "wheelbase_m": 0.67,
                                         "track_m": 0.448})
    assert obj["electrical_energy_j"] > 0.0 and 15.0 < obj["battery_v_final"] < 16.8
    rc, out, _ = _run(["--profile", "paper", "--scenario", "field", "--controller", "ah2", "--duration", "1", "--json"], capsys)
    paper = json.loads(out)
    assert rc == 0 and set(paper) == set(cli_sim.JSON_KEYS) | {cli_sim.BODY_JSON_KEY}
    assert paper["body"] == pytest.approx({"wheel_radius_m": 0.05, "mass_total_kg": 3.1 + 4 * 0.35,
                                           "wheelbase_m": 0.25 * 2 ** 0.5, "track_m": 0.25 * 2 ** 0.5})
    assert _run(["--cruise", "0", "--duration", "1"], capsys)[0] == 2
    rc, _, err = _run(["--profile", "moon"], capsys)      # refused where every setting is checked: hil.settings
    assert rc == 2 and "unknown profile 'moon'" in err and err.count("\n") == 1


def test_profile_is_checked_and_names_its_encoder():
    with pytest.raises(ConfigError, match="unknown profile"):
        WorldConfig(profile="moon")
    assert effective_cpr(WorldConfig()) == param_table().default("ENC_CPR")
    assert effective_cpr(WorldConfig(profile="robot")) == 3960.0


def test_robot_toml_replaces_the_parameters_and_a_bad_one_is_refused(capsys, tmp_path):
    from plant.profiles import ROBOT_TOML
    from plant.world import World
    mine = tmp_path / "measured.toml"
    mine.write_text(ROBOT_TOML.read_text().replace("mu = 0.6 ", "mu = 0.3 "))
    assert World(WorldConfig(profile="robot", robot_toml=str(mine))).profile.traction.mu == 0.3
    assert _run(["--profile", "robot", "--robot-toml", str(tmp_path / "none.toml"), "--duration", "1"], capsys)[0] == 2
    (tmp_path / "bad.toml").write_text(ROBOT_TOML.read_text().replace("mu = 0.6 ", "mu_typo = 0.6 "))
    rc, _, err = _run(["--profile", "robot", "--robot-toml", str(tmp_path / "bad.toml"), "--duration", "1"], capsys)
    assert rc == 2 and "unknown key 'mu_typo'" in err


def test_a_robot_file_whose_contact_the_physics_rate_cannot_resolve_exits_2(capsys, tmp_path):
    from plant.profiles import ROBOT_TOML
    light = tmp_path / "no_rotor.toml"
    light.write_text(ROBOT_TOML.read_text().replace("rotor_inertia_kgm2 = 1.0e-6", "rotor_inertia_kgm2 = 0.0"))
    rc, _, err = _run(["--profile", "robot", "--robot-toml", str(light), "--duration", "1"], capsys)
    assert rc == 2 and "rate_hz >=" in err
