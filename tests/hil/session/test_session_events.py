"""Honest counters and events (issue 13 item 9, session part): the firmware's own counters say how
old they are, and why a session ended early is in /events (foxglove.Log, ERROR) of the closed file."""

from __future__ import annotations

import pytest

from hil.errors import HandshakeError, LinkTimeout
from hil.record import open_recording
from hil.record.output import partial_name
from hil.session import Session, SessionConfig
from hil.summary import format_table, session_rows
from hil.session import VerdictCriteria

from conftest import BUILD, require

ERROR = 4


def events(path):
    return [(p["level"], p["message"]) for _, _, _, p in open_recording(path).iter_messages(["/events"])]


def test_firmware_counters_say_they_are_the_last_telemetry_and_how_old(tmp_path, avr_elf):
    # nothing from the firmware reaches the rig after 1 s: its counters stop at the telemetry of 0.99 s
    res = Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=2.0, faults=["rx-drop=1@1s"],
                                verdict=VerdictCriteria(min_reply_fraction=0.4))).run()
    flat = res.flat()
    assert flat["fw_counters_time_s"] == pytest.approx(0.99)
    assert flat["fw_counters_age_s"] == pytest.approx(1.01)
    assert flat["fw_telemetry_received"] < flat["fw_telemetry_expected"] == 20
    table = format_table(session_rows(flat))
    assert "as of the last HIL_TELEMETRY received, t=0.99 s, 1.01 s before the end" in table


def test_a_session_that_ends_early_says_why_in_events(tmp_path, avr_elf):
    rec = tmp_path / "stall.mcap"
    with pytest.raises(LinkTimeout) as exc:
        Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=3.0, timeout_s=0.3, faults=["stall=500ms@1s"],
                              record=rec)).run()
    kept = partial_name(rec)              # a session that could not finish keeps its recording beside the name
    assert not rec.exists() and kept.exists()
    level, text = events(kept)[-1]
    assert level == ERROR and text == f"session ended early: {exc.value}"
    assert not open_recording(kept).truncated


def test_a_failed_handshake_is_in_events(tmp_path, avr_elf):
    # an echo firmware: it answers every byte, but never with HIL_FIRMWARE_INFO
    rec = tmp_path / "echo.mcap"
    with pytest.raises((LinkTimeout, HandshakeError)):
        Session(SessionConfig(profile="paper", scenario="rect", target="sim", elf=require(BUILD / "tools" / "testfw_notick.elf"), handshake_timeout_s=0.3,
                              record=rec)).run()
    level, text = events(partial_name(rec))[-1]
    assert level == ERROR and text.startswith("session ended early: ") and "handshake" in text


def test_the_verdict_is_the_last_event_of_a_completed_session(tmp_path, avr_elf):
    rec = tmp_path / "ok.mcap"
    Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=0.5, record=rec)).run()
    assert events(rec)[-1] == (2, "verdict: pass")
