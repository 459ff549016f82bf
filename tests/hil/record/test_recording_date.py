"""Issue 32 item 4: a recording says when its session ran: the wall-clock start (UTC) in the hil.session
metadata and in ``hil info`` (table and --json); log times stay session time from 0 (replay and check
run on them, and two runs of one session record the same messages)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from datetime import datetime

from conftest import ROOT
from hil.record import open_recording
from hil.session import Session, SessionConfig


def test_a_recording_carries_the_wall_clock_start_of_its_session(tmp_path, avr_elf):
    rec = tmp_path / "dated.mcap"
    before = time.time_ns()
    Session(SessionConfig(target="sim", duration_s=0.3, record=rec)).run()
    after = time.time_ns()
    meta = open_recording(rec).metadata["hil.session"]
    started = int(meta["started_unix_ns"])
    assert before <= started <= after
    stamp = datetime.strptime(meta["started_utc"], "%Y-%m-%dT%H:%M:%S.%fZ")
    assert abs(_utc_epoch(stamp) * 1e6 - started / 1000) <= 1.0       # the same instant, to the microsecond
    r = subprocess.run([sys.executable, "-m", "hil", "info", str(rec)], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    shown = meta["started_utc"].replace("T", " ").rstrip("Z")
    assert f"started:   {shown} UTC" in r.stdout
    j = subprocess.run([sys.executable, "-m", "hil", "info", str(rec), "--json"], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert json.loads(j.stdout)["started_utc"] == meta["started_utc"]
    # the messages stay a function of the session alone: two runs differ in their metadata, not in /events
    assert not any("started" in m["message"] for _, _, _, m in open_recording(rec).iter_messages(["/events"]))


def _utc_epoch(naive_utc: datetime) -> float:
    from datetime import timezone

    return naive_utc.replace(tzinfo=timezone.utc).timestamp()
