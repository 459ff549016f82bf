"""The closed-loop re-run of ``hil check --firmware`` takes the recording's own plant profile."""

from __future__ import annotations

from pathlib import Path

from hil.check.loading import RunData
from hil.check.rerun import session_config_of


def _run(session: dict[str, str]) -> RunData:
    return RunData(actuators=[], telemetry=[], frames=[], truth=[], reference=[], session=session, replay={},
                   golden={}, truncated=False, damage=None)


def test_rerun_keeps_the_robot_profile(tmp_path):
    run = _run({"scenario": "field", "controller": "ah2", "duration_s": "20.0", "profile": "robot",
                "robot_toml": "None"})
    cfg = session_config_of(run, Path("fw.elf"), None, tmp_path / "loop.mcap")
    assert cfg.profile == "robot" and cfg.robot_toml is None


def test_rerun_of_a_recording_without_a_profile_is_the_paper_profile(tmp_path):
    cfg = session_config_of(_run({"scenario": "rect", "duration_s": "5.0"}), Path("fw.elf"), 2.0, tmp_path / "l.mcap")
    assert cfg.profile == "paper" and cfg.duration_s == 2.0
