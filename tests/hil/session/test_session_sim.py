"""End to end: the AVR build under simavr, the plant, the link, the recording."""

from __future__ import annotations

import json

import pytest
from mcap.reader import make_reader

from hil import dialect
from hil.session import Session, SessionConfig

DURATION_S = 3.0


def run_session(tmp_path, name, **kw):
    cfg = SessionConfig(profile="paper", target="sim", scenario="rect", controller="ah2", uncertainty=0.2, variation="const",
                        duration_s=DURATION_S, seed=7, record=tmp_path / f"{name}.mcap", **kw)
    return Session(cfg).run()


@pytest.fixture(scope="module")
def session_pair(tmp_path_factory, avr_elf, bridge_binary):
    tmp = tmp_path_factory.mktemp("sim")
    return run_session(tmp, "a"), run_session(tmp, "b")


def read_all(path):
    """Every message of a recording with the real mcap reader: (topic, log_time, data)."""
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        return [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]


def test_session_completes_and_tracks(session_pair):
    res, _ = session_pair
    assert res.ok
    steps = int(round(DURATION_S * 100))
    assert res.timing["steps"] == steps
    assert res.timing["deadline_misses"] == 0
    assert res.link["frames_rx"] >= steps          # one HIL_ACTUATOR per step, plus telemetry
    assert res.link["crc_errors"] == 0 and res.link["seq_gaps"] == 0
    assert res.identity["board"] == "avr"
    assert res.identity["dialect_hash"] == f"0x{dialect.dialect_hash():08x}"
    assert 0 < res.timing["step_cycles_median"] <= res.timing["step_cycles_max"]
    assert res.metrics["rms_position_error_m"] < 0.5


def test_recording_has_every_byte_and_message(session_pair):
    res, _ = session_pair
    msgs = read_all(res.record)
    topics = [t for t, _, _ in msgs]
    steps = res.timing["steps"]
    assert topics.count("/mavlink/tx/HIL_SENSOR_FRAME") == steps
    assert topics.count("/mavlink/rx/HIL_ACTUATOR") >= steps
    assert "/mavlink/tx/HEARTBEAT" in topics and "/mavlink/rx/HIL_FIRMWARE_INFO" in topics
    assert topics.count("/plant/truth") == steps
    assert topics.count("/reference/step") == steps
    # the raw channels hold exactly the bytes the counters saw, and they decode to the same messages
    from hil.record.reader import open_recording

    rec = open_recording(res.record)
    raw_tx = b"".join(p.data for t, _, _, p in rec.iter_messages(["/link/tx"]))
    raw_rx = b"".join(p.data for t, _, _, p in rec.iter_messages(["/link/rx"]))
    assert len(raw_tx) == res.link["bytes_tx"]
    assert len(raw_rx) == res.link["bytes_rx"]
    mav = dialect.codec()
    decoded = [m for m in mav.parse_buffer(raw_rx) if m.get_type() != "BAD_DATA"]
    acts = [m for m in decoded if m.get_type() == "HIL_ACTUATOR"]
    json_acts = [json.loads(d) for t, _, d in msgs if t == "/mavlink/rx/HIL_ACTUATOR"]
    assert len(acts) == len(json_acts)
    assert [list(m.torque) for m in acts] == [j["torque"] for j in json_acts]


def test_lockstep_is_deterministic(session_pair):
    a, b = session_pair

    def decoded(path):
        # raw records also carry host time, which differs run to run: compare the decoded
        # streams of both directions with their emulated-time stamps
        return [(t, lt, d) for t, lt, d in read_all(path) if t.startswith("/mavlink/")]

    dec_a, dec_b = decoded(a.record), decoded(b.record)
    assert len(dec_a) > 300
    assert dec_a == dec_b
    def tracking(m):
        return {k: v for k, v in m.items() if k != "wall_s"}

    assert tracking(a.metrics) == tracking(b.metrics)
    assert a.timing["step_cycles_median"] == b.timing["step_cycles_median"]


def test_firmware_agrees_with_float64_reference(session_pair):
    res, _ = session_pair
    assert res.reference["ref_steps_compared"] == res.timing["steps"]
    # float32 on the AVR vs float64: agreement within 1e-3 N m on a 1.5 N m scale
    assert res.reference["ref_torque_max_abs_err"] < 1e-3
