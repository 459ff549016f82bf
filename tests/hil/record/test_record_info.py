"""info(), format_info() and the bench figures on real files."""

from __future__ import annotations

import json

import pytest

from hil.record import format_info, info
from hil.bench.recording import measure
from helpers.sample import SESSION_METADATA, write_sample


def test_info_counts_duration_and_metadata(tmp_path):
    n = write_sample(tmp_path / "s.mcap", steps=100)
    d = info(tmp_path / "s.mcap")
    json.dumps(d)  # the --json form must serialise as is
    assert d["message_count"] == n and not d["truncated"] and d["bytes_lost"] == 0
    counts = {c["topic"]: c["count"] for c in d["channels"]}
    assert counts == {"/events": 10, "/link/rx": 100, "/link/tx": 100, "/plant/truth": 100,
                      "/reference/step": 100}
    assert d["start_ns"] == 0 and d["end_ns"] == 99 * 10_000_000 + 500_000
    assert abs(d["duration_s"] - 0.9905) < 1e-9
    assert d["metadata"]["hil.session"] == SESSION_METADATA
    assert d["metadata"]["hil.result"] == {"steps": "100"}


def test_format_info_is_a_table(tmp_path):
    write_sample(tmp_path / "s.mcap", steps=20)
    path = tmp_path / "s.mcap"
    path.write_bytes(path.read_bytes()[:-100])  # lose the footer
    text = format_info(info(path))
    assert "TRUNCATED" in text and "hil recover" in text
    rows = {line.split()[0]: line.split() for line in text.splitlines()
            if line.startswith("/")}
    assert rows["/link/tx"][1:4] == ["hil.raw.v1", "-", "20"]
    assert rows["/events"][2] == "foxglove.Log"
    assert "scenario" in text and "circle" in text


def test_bench_reports_throughput():
    figures = measure(n=2000)
    assert figures["messages"] == 2000 and figures["read_count"] == 2000
    assert figures["write_msgs_per_s"] > 0 and figures["read_msgs_per_s"] > 0


def test_log_time_order_sorts_stably(tmp_path):
    from hil.record import Recorder, open_recording
    with Recorder(tmp_path / "o.mcap") as rec:
        for t in (30, 10, 20, 10):
            rec.json("/plant/truth", {"t": t, "order": t * 10 + 1}, t)
        rec.raw("rx", b"z", 5, 10)
    r = open_recording(tmp_path / "o.mcap")
    assert [m[1] for m in r.iter_messages()] == [30, 10, 20, 10, 10]
    ordered = list(r.iter_messages(log_time_order=True))
    assert [m[1] for m in ordered] == [10, 10, 10, 20, 30]
    assert [m[0] for m in ordered[:3]] == ["/plant/truth", "/plant/truth", "/link/rx"]


def test_session_metadata_makes_strings():
    from hil.record import session_metadata
    assert session_metadata(seed=7, baud=1_000_000, parameters={"BETA": 0.3}, target="host",
                            git_revision=None) == {
        "seed": "7", "baud": "1000000", "parameters": '{"BETA": 0.3}', "target": "host",
        "git_revision": ""}


def test_info_on_a_host_recording_shows_session_time(tmp_path, host_binary):
    """A host session's log times follow the host's clock; hil info leads with the session's own time."""
    from hil.record import info as info_of
    from hil.record import open_recording
    from hil.session import Session, SessionConfig

    rec = tmp_path / "host.mcap"
    Session(SessionConfig(profile="paper", scenario="rect", target="host", duration_s=1.0, record=rec)).run()
    d = info_of(rec)
    assert d["session_s"] == pytest.approx(1.0, abs=0.011)        # 100 steps of 10 ms, whatever the wall time
    assert d["log_clock"] == "wall"
    truth = [p["t"] for _, _, _, p in open_recording(rec).iter_messages(["/plant/truth"])]
    assert d["session_s"] == pytest.approx(truth[-1], abs=1e-9)                 # the plant's own time
    assert "1.000 s of session time" in format_info(d)
