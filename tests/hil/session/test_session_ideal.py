"""`hil run --ideal` (issue 28 item 5): a session on the simulated board with the robot profile's non-idealities
switched off runs the ideal limit's plant, and its recording names what was ideal; bad --ideal is refused in one line."""

from __future__ import annotations

import pytest

from hil.errors import ConfigError
from hil.params import ParamTable
from hil.record import open_recording
from hil.session import Session, SessionConfig


def test_an_ideal_session_runs_and_records_what_was_ideal(tmp_path, avr_elf):
    rec_path = tmp_path / "ideal.mcap"
    result = Session(SessionConfig(target="sim", elf=avr_elf, profile="robot", ideal="all,-traction", scenario="field",
                                   duration_s=2.0, record=rec_path)).run()
    assert result.ok, result.failure
    rec = open_recording(rec_path)
    meta = rec.metadata["hil.session"]
    assert meta["ideal"] == "motor,friction,rotor,sensors,gains" and meta["profile"] == "robot"
    truth = [m for _, _, _, m in rec.iter_messages(["/plant/truth"])]
    assert len(truth) >= 190 and truth[-1]["t"] == pytest.approx(2.0, abs=0.02)



def test_the_board_gets_the_paper_gains_only_when_the_gains_are_ideal():
    robot = SessionConfig(target="sim", profile="robot", scenario="field").controller_params()
    paper_gains = SessionConfig(target="sim", profile="robot", scenario="field", ideal="gains").controller_params()
    assert robot["BETA"] == 0.2 and "BETA" not in paper_gains and "WALL_GAIN" not in paper_gains
    assert paper_gains["R_WHEEL"] == robot["R_WHEEL"] == 0.065 and paper_gains["ENC_CPR"] == robot["ENC_CPR"] == 3960.0


@pytest.mark.parametrize("ideal, profile, io, said", [("wheels", "robot", "serial", "unknown non-ideality 'wheels'"),
                                                     ("all", "paper", "serial", "needs --profile robot"),
                                                     ("motor", "robot", "pins", "with --io pins")])
def test_bad_ideal_is_refused_before_the_session(ideal, profile, io, said, avr_elf):
    cfg = SessionConfig(target="sim", elf=avr_elf, profile=profile, ideal=ideal, io=io, duration_s=1.0)
    with pytest.raises(ConfigError, match=said):
        cfg.validate(ParamTable.load())
