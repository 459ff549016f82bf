"""hil.settings: one default, one range and one choice list per setting on every surface (hil run, hil sim,
hil campaign run, SessionConfig, campaign specs, the pytest plugin); the precedence of a controller parameter
(built-in default < profile table < spec < explicit); a campaign row rerun from what it recorded."""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pytest

from hil import settings
from hil.campaign.results import read_results
from hil.campaign.spec import CampaignSpec, spec_from_dict
from hil.cli import build_parser, main
from hil.errors import ConfigError
from hil.params import ParamTable
from hil.session import SessionConfig
from plant.params import ControllerParams, param_table
from plant.sim import controller_params_for, run_closed_loop
from plant.world import WorldConfig

ROOT = Path(__file__).resolve().parents[2]
ROBOT_TABLE = param_table().profile_values("robot")


def _parser(command: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command]


def _parsed(command: str, *argv: str) -> argparse.Namespace:
    if command == "campaign":
        return _parser("campaign").parse_args(["run", "--out", "x.parquet", *argv])
    return _parser(command).parse_args(list(argv))


def test_every_surface_starts_from_the_one_default():
    run, sim, camp, cfg = _parsed("run"), _parsed("sim"), CampaignSpec(), SessionConfig()
    for s in settings.SETTINGS:
        assert getattr(cfg, s.field) == (dict(s.default) if s.field == "params" else s.default), s.field
        if s.field != "params":
            assert getattr(run, s.dest) == s.default, s.field
        if s.field in ("profile", "scenario", "uncertainty", "variation", "rate_hz", "duration_s", "seed",
                       "robot_toml"):
            assert getattr(sim, s.dest) == s.default, s.field
        if s.field in settings.GRID_AXES and s.field != "controller":
            assert getattr(camp, s.field) == [s.default], s.field
    assert camp.seeds == [settings.default("seed")] and camp.rate_hz == settings.default("rate_hz")
    # the comparing commands run both controllers; a session runs one
    assert sim.controller == "both" and camp.controller == list(settings.COMPARED) and cfg.controller == "ah2"
    # nothing given on `hil campaign run`: the spec's axis (else the default) stands
    assert all(getattr(_parsed("campaign"), settings.setting(f).dest) is None for f in settings.GRID_AXES)
    from hil import pytest_plugin

    assert pytest_plugin.DEFAULT_BAUD == settings.default("baud") == SessionConfig().baud
    # the robot profile on the field: what a newcomer's `hil run` and `hil_session()` both run
    assert (cfg.profile, cfg.scenario, cfg.seed) == ("robot", "field", 1)


def test_every_command_offers_the_same_choices_and_help():
    helps = {c: " ".join(_parser(c).format_help().split()) for c in ("run", "sim")}
    for s in settings.SETTINGS:
        if s.field in ("baud",):
            continue
        for command, text in helps.items():
            assert s.flag in text and " ".join(s.help.split())[:40] in text, (command, s.field)
    for choice in (*settings.SCENARIOS, *settings.VARIATIONS, *settings.PROFILES):
        assert all(choice in text for text in helps.values())


@pytest.mark.parametrize("field, value, words", [
    ("uncertainty", 0.95, ["--uncertainty 0.95", "[0, 0.9]"]),   # hil sim took 0.95 before, hil run refused it
    ("uncertainty", -0.1, ["--uncertainty -0.1"]),
    ("rate_hz", 1e6, ["--rate", "out of range"]),
    ("scenario", "moon", ["unknown scenario 'moon'", "rect, triangle, field"]),
    ("variation", "wobble", ["unknown variation 'wobble'"]),
    ("profile", "realistic", ["unknown profile 'realistic'"]),
    ("seed", -1, ["--seed -1"]),
    ("duration_s", math.inf, ["--duration inf"]),
])
def test_a_bad_value_is_refused_the_same_way_everywhere(field, value, words, capsys):
    with pytest.raises(ConfigError) as api:
        SessionConfig(**{field: value}).validate(ParamTable.load())
    axis = "seeds" if field == "seed" else field
    with pytest.raises(ConfigError) as spec:          # an axis is a list; seeds and the rate are not
        spec_from_dict({"campaign": {axis: value if field in ("seed", "rate_hz") else [value]}})
    for w in words:
        assert w in str(api.value) and (w in str(spec.value) or field == "seed"), (w, api.value, spec.value)
    flag = settings.setting(field).flag
    text = "inf" if value == math.inf else str(value)
    for command in (["run", "--quiet"], ["sim"]):
        assert main([*command, f"{flag}={text}", "--duration" if field != "duration_s" else "--seed", "1"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and all(w in err for w in words), err


def test_parameter_precedence_default_then_profile_table_then_explicit():
    """One WorldConfig, three layers: GAMMA_1 from params.toml, FRIC from [profiles.robot], BETA given."""
    base = ControllerParams.from_toml()
    cfg = WorldConfig(scenario="field", controller="h2", profile="robot", params={"BETA": 2.0})
    got = controller_params_for(cfg, base)
    assert got.BETA == 2.0                                   # explicit over the profile's 0.2
    assert got.FRIC == ROBOT_TABLE["FRIC"] != base.FRIC      # the profile's table over the default
    assert got.GAMMA_1 == base.GAMMA_1                       # the built-in default where nothing else speaks
    assert controller_params_for(WorldConfig(scenario="field", profile="robot"), base).BETA == ROBOT_TABLE["BETA"]
    # the session's parameters follow the same order (what it sets on the board and records)
    session = SessionConfig(profile="robot", scenario="field", params={"BETA": 2.0}).controller_params()
    assert session["BETA"] == 2.0 and session["FRIC"] == ROBOT_TABLE["FRIC"]
    assert SessionConfig(profile="robot", scenario="field").controller_params()["BETA"] == ROBOT_TABLE["BETA"]


def test_hil_sim_param_is_not_overridden_by_the_profile(capsys):
    """The issue's case: the same RMS with and without --param BETA=2.0 before the fix (0.0677691181735465)."""
    argv = ["sim", "--profile", "robot", "--scenario", "field", "--controller", "h2", "--duration", "10",
            "--seed", "0", "--json"]
    assert main(argv) == 0
    plain = json.loads(capsys.readouterr().out)["rms_position_error_m"]
    assert main([*argv, "--param", "BETA=2.0"]) == 0
    beta2 = json.loads(capsys.readouterr().out)["rms_position_error_m"]
    assert beta2 != plain
    want = run_closed_loop(WorldConfig(scenario="field", controller="h2", duration_s=10.0, seed=0, profile="robot",
                                       params={"BETA": 2.0}), ControllerParams.from_toml()).metrics
    assert beta2 == want["rms_position_error_m"]      # what ran is the BETA asked for


def _spec(tmp_path, text: str) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


def _same(row: dict, again: dict) -> list:
    """The numeric figures of a row that its rerun does not reproduce exactly (NaN equals NaN)."""
    from hil.campaign.runner import CONFIG_KEYS

    names = [k for k, v in again.items() if row.get(k) is not None and k not in CONFIG_KEYS and k != "wall_s"
             and isinstance(v, (int, float))]       # (the batched kernel's rows leave the estimate's figures out)
    assert "rms_position_error_m" in names and len(names) > 5, names
    return [k for k in names if not (row[k] == again[k] or (math.isnan(row[k]) and math.isnan(again[k])))]


def _rerun(row: dict) -> dict:
    """A row's figures from its recorded configuration alone (every controller parameter as it recorded it)."""
    cfg = json.loads(row["config"])
    world = WorldConfig(scenario=cfg["scenario"], controller=cfg["controller"], uncertainty=cfg["uncertainty"],
                        variation=cfg["variation"], seed=cfg["seed"], control_rate_hz=cfg["rate_hz"],
                        duration_s=cfg["duration_s"], profile=cfg["profile"], params=cfg["controller_params"])
    return run_closed_loop(world, ControllerParams.from_toml()).metrics


def test_campaign_rows_run_what_they_say_and_rerun_bit_for_bit(tmp_path, capsys):
    """A spec's BETA 2.0 on the robot profile runs at 2.0 (it ran at the profile's 0.2 before); --param on the
    command line wins over the spec's; each row, rerun from its recorded configuration, gives its figures."""
    spec = _spec(tmp_path, '[campaign]\ntarget = ["reference"]\nscenario = ["field"]\ncontroller = ["h2"]\n'
                           'profile = ["robot", "paper"]\nseeds = [0]\nduration_s = 1.0\n'
                           '[campaign.params]\nBETA = [0.2, 2.0]\n')
    assert main(["campaign", "run", str(spec), "--out", str(tmp_path / "s.parquet"), "--jobs", "1", "--quiet"]) == 0
    rows = read_results(tmp_path / "s.parquet")[0]
    assert {(r["profile"], r["param_BETA"], r["loop"]) for r in rows} == {
        ("robot", 0.2, "per_run"), ("robot", 2.0, "per_run"), ("paper", 0.2, "batch"), ("paper", 2.0, "batch")}
    err = {(r["profile"], r["param_BETA"]): r["rms_position_error_m"] for r in rows}
    assert err[("robot", 2.0)] != err[("robot", 0.2)]       # equal before the fix: the profile's 0.2 ran twice
    for row in rows:
        ran = json.loads(row["config"])["controller_params"]
        assert ran["BETA"] == row["param_BETA"]
        if row["profile"] == "robot":
            assert ran["FRIC"] == ROBOT_TABLE["FRIC"]          # the rest of the profile's table still applies
        assert _same(row, _rerun(row)) == [], row["run_id"]
    # an explicit --param over the spec's axis
    assert main(["campaign", "run", str(spec), "--out", str(tmp_path / "p.parquet"), "--profile", "robot",
                 "--param", "BETA=3.0", "--jobs", "1", "--quiet"]) == 0
    (row,) = read_results(tmp_path / "p.parquet")[0]
    assert row["param_BETA"] == 3.0 and json.loads(row["config"])["controller_params"]["BETA"] == 3.0
    assert _same(row, _rerun(row)) == []


def test_the_defaults_table_in_docs_is_the_models():
    """docs/settings.md is generated: `python -m hil.settings --markdown > docs/settings.md`."""
    assert (ROOT / "docs" / "settings.md").read_text() == settings.defaults_markdown()


def test_a_recording_states_the_parameters_that_ran(tmp_path, host_binary):
    """A host session of the robot profile with BETA=2.0: the board, its recording and the float64 twin all
    have 2.0 over the profile's 0.2, and the rest of the profile's table under it."""
    from hil.record import open_recording
    from hil.session import Session

    runs = {}
    for name, params in (("given", {"BETA": 2.0}), ("profile", {})):
        res = Session(SessionConfig(target="host", profile="robot", scenario="field", controller="h2",
                                    duration_s=1.0, params=params, record=tmp_path / f"{name}.mcap")).run()
        meta = open_recording(res.record).metadata
        runs[name] = (res, {k: float(v) for k, v in meta["hil.params"].items()}, meta["hil.session"])
        assert res.reference["ref_torque_max_abs_err"] < 1e-3, name     # the twin ran what the board ran
    (res, in_force, session), (base, base_force, _) = runs["given"], runs["profile"]
    assert in_force["BETA"] == 2.0 and base_force["BETA"] == ROBOT_TABLE["BETA"]
    assert in_force["FRIC"] == base_force["FRIC"] == ROBOT_TABLE["FRIC"]
    assert in_force["GAMMA_1"] == param_table().default("GAMMA_1")
    assert session["params"] == "BETA=2.0"
    assert res.metrics["rms_position_error_m"] != base.metrics["rms_position_error_m"]
