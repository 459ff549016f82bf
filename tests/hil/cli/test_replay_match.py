"""Issue 32 item 5: ``hil replay`` says whether its output matched the source (the firmware's HIL_ACTUATOR
replies against the recording's, bit for bit), and its output carries the Foxglove channels of what the
replayed firmware said, equal to the source session's own."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import BUILD, ROOT, require
from hil.record import open_recording
from hil.replay.match import compare
from hil.session import Session, SessionConfig

GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"


def hil(*args):
    return subprocess.run([sys.executable, "-m", "hil", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_a_replay_of_a_golden_into_its_build_says_it_matched(avr_elf):
    r = hil("replay", str(GOLDEN), "--until", "3", "--expect-match")
    assert r.returncode == 0, r.stderr
    assert "matched the source: 301 of 301 HIL_ACTUATOR replies identical" in r.stdout
    j = json.loads(hil("replay", str(GOLDEN), "--until", "3", "--json").stdout)
    assert j["match"]["matched"] is True and j["match"]["compared"] == j["actuators"] == 301
    assert j["match"]["source_only"] == 1699 and j["match"]["cut"] is True


def _doctored_copy(src, dst, nth: int) -> None:
    """``src`` with the torques of its ``nth`` recorded HIL_ACTUATOR reply changed (as if that firmware
    had answered otherwise); every other record as it was."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        reader, w = make_reader(f_in), Writer(f_out)
        w.start()
        summary = reader.get_summary()
        schemas = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        chans = {cid: w.register_channel(c.topic, c.message_encoding, schemas.get(c.schema_id, 0), c.metadata)
                 for cid, c in summary.channels.items()}
        for name, data in ((m.name, m.metadata) for m in reader.iter_metadata()):
            w.add_metadata(name, data)
        k = 0
        for _, channel, msg in reader.iter_messages(log_time_order=False):
            data = msg.data
            if channel.topic == "/mavlink/rx/HIL_ACTUATOR":
                if k == nth:
                    m = json.loads(data)
                    m["torque"][2] += 0.25
                    data = json.dumps(m).encode()
                k += 1
            w.add_message(chans[channel.id], msg.log_time, data, msg.publish_time, msg.sequence)
        w.finish()


def test_a_replay_that_answers_otherwise_is_reported_and_fails_expect_match(tmp_path, avr_elf):
    doctored = tmp_path / "doctored.mcap"
    _doctored_copy(GOLDEN, doctored, nth=42)
    r = hil("replay", str(doctored), "--until", "3", "--expect-match")
    assert r.returncode == 1
    assert "did not match the source" in r.stderr
    assert "differs from the source: 300 of 301 HIL_ACTUATOR replies identical" in r.stdout
    assert "largest torque difference 0.25 N.m; first: reply 42" in r.stdout


def test_compare_names_the_first_difference_and_the_largest():
    source = [(0, (1.0, 2.0, 3.0, 4.0)), (1, (1.0, 2.0, 3.0, 4.0)), (2, (0.0, 0.0, 0.0, 0.0))]
    replayed = [(0, (1.0, 2.0, 3.0, 4.0)), (1, (1.0, 2.5, 3.0, 4.0))]
    m = compare(source, replayed)
    assert (m.compared, m.identical, m.source_only, m.replay_only) == (2, 1, 1, 0)
    assert m.max_torque_diff == pytest.approx(0.5) and not m.matched
    assert m.first_difference.startswith("reply 1 (frame_seq 1 vs 1)")
    assert "differs from the source: 1 of 2" in m.sentence() and "stopped answering" in m.sentence()
    assert compare(source[:2], source[:2]).matched and not compare([], []).matched


def test_the_replays_output_carries_the_foxglove_channels_of_what_the_firmware_said(tmp_path, avr_elf):
    src = tmp_path / "src.mcap"
    Session(SessionConfig(target="sim", scenario="field", duration_s=1.0, record=src)).run()
    out = tmp_path / "replayed.mcap"
    r = hil("replay", str(src), "--out", str(out), "--expect-match")
    assert r.returncode == 0, r.stderr
    a, b = open_recording(src), open_recording(out)
    for topic in ("/pose/estimate", "/scene/wheels", "/scene/beams", "/scene/arena", "/scene/robot", "/path/desired"):
        mine = [m for _, _, _, m in b.iter_messages([topic])]
        theirs = [m for _, _, _, m in a.iter_messages([topic])]
        assert mine and mine == theirs, topic
    assert "/tf" not in b.channels and "/pose/true" not in b.channels     # no plant in a replay
