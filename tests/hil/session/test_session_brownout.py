"""A board event from the plant: the robot's logic battery (Table 6 battery (1)) falls below its 5 V cutoff during
a session on the simulated board (simavr): the session logs it as a board event and fails (exit 1) with one line."""

from __future__ import annotations

import pytest

from hil.errors import SessionFailed
from hil.record import open_recording
from hil.session import Session, SessionConfig
from plant.profiles import ROBOT_TOML


def test_a_logic_brownout_ends_the_session_as_a_board_event(tmp_path, avr_elf):
    # soc 0.00152: the 0.3 A load crosses 5 V at soc 0.0015, after (0.00002 x 3600 x 6.4 / 0.3) = 1.5 s
    text = ROBOT_TOML.read_text()
    old = "soc_start = 0.9             # ASSUMED: charged, rested (21 h"
    assert old in text
    toml = tmp_path / "robot.toml"
    toml.write_text(text.replace(old, "soc_start = 0.00152   # (21 h", 1))
    rec_path = tmp_path / "brownout.mcap"
    with pytest.raises(SessionFailed) as exc:
        Session(SessionConfig(target="sim", elf=avr_elf, profile="robot", robot_toml=toml, scenario="field",
                              duration_s=4.0, record=rec_path)).run()
    msg = str(exc.value)
    assert "board event: brown-out" in msg and "t=1.5" in msg and len(msg.splitlines()) == 1
    assert exc.value.exit_code == 1
    rec = open_recording(rec_path)                 # what ran up to the event is kept, and readable
    texts = [m.get("message", "") for _, _, _, m in rec.iter_messages(["/events"])]
    assert any("board event: brown-out" in t for t in texts)
    truth = [m for _, _, _, m in rec.iter_messages(["/plant/truth"])]
    assert 140 <= len(truth) <= 160 and truth[-1]["t"] == pytest.approx(1.5, abs=0.06)
