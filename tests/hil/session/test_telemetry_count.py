"""Issue 32 item 8: the summary counts the control loop's HIL_TELEMETRY against what the loop expects (the
answer to HIL_RESET before the loop is not one of them: it said "201 of 200 received")."""

from __future__ import annotations

from hil.session import Session, SessionConfig
from hil.summary import format_table, session_rows


def test_telemetry_received_is_the_loops_against_the_loops_expected(avr_elf):
    session = Session(SessionConfig(target="sim", duration_s=2.0))
    flat = session.run().flat()
    assert flat["fw_telemetry_expected"] == 20 and flat["fw_telemetry_received"] == 20
    assert len(session.port.telemetry) == 21                 # the reset's answer is still kept, just not counted
    assert "(20 of 20 received)" in format_table(session_rows(flat))
