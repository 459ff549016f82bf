"""The host build survives faults as simavr does (issue 13 item 6): lossy faults keep the plant's
fixed schedule, timed faults act on session time (the host build runs several times faster than
the wall clock), and its nanosecond step times are not judged against the AVR's cycle budget."""

from __future__ import annotations

import pytest

from hil.errors import SessionFailed
from hil.record import open_recording
from hil.session import Session, SessionConfig
from hil.session import VerdictCriteria

RELAXED = VerdictCriteria(min_reply_fraction=0.5)


def host(tmp_path, name, **kw):
    cfg = SessionConfig(profile="paper", scenario="rect", target="host", seed=3, record=tmp_path / f"{name}.mcap", **kw)
    session = Session(cfg)
    return session, session.run()


def test_lost_frames_keep_the_schedule_instead_of_ending_the_session(tmp_path, host_binary):
    _, res = host(tmp_path, "drop", duration_s=2.0, faults=["drop=0.05@0.5s"], verdict=RELAXED)
    assert res.timing["steps"] == 200
    assert res.link["inj_dropped_frames"] > 0
    assert 0.5 < res.timing["replies"] / 200 < 1.0
    assert res.ok, res.failure
    step = next(c for c in res.verdict["criteria"] if c["name"] == "step_period_fraction")
    assert step["passed"] is None and "host" in step["note"]


def test_a_stall_on_the_host_build_is_survived(tmp_path, host_binary):
    session, res = host(tmp_path, "stall", duration_s=2.0, faults=["stall=300ms@1s"], verdict=RELAXED)
    assert res.timing["steps"] == 200
    lost = {s.k for s in session.steps if not s.answered}
    # every frame inside the 30 stalled periods; the one written on the stall's first instant (k = 100)
    # falls either side of it on the host's clock, which runs at wall speed while the rig waits
    assert set(range(101, 130)) <= lost
    after = [k for k in range(135, 200) if k not in lost]
    assert len(after) >= 0.9 * 65                                 # control resumes after it


def test_a_timed_reset_fires_on_session_time(tmp_path, host_binary):
    s = Session(SessionConfig(profile="paper", scenario="rect", target="host", duration_s=3.0, faults=["reset@1s"], record=tmp_path / "r.mcap"))
    with pytest.raises(SessionFailed, match="reset"):
        s.run()
    events = [(log, p["message"]) for _, log, _, p in open_recording(tmp_path / "r.mcap").iter_messages(["/events"])]
    fired = [log for log, text in events if "resetting the MCU" in text]
    assert len(fired) == 1
    assert fired[0] - s.faults.link_ns(1.0) < 20_000_000          # at session time 1 s (within two periods)
