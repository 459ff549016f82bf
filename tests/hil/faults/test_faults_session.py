"""Whole sessions under injected faults: the real AVR firmware under simavr, in lockstep.

Figures are printed (run with -s to see them); the assertions are what counts. Sessions that
lose replies keep the plant on its fixed schedule (hil.session.loop.ControlLoop._await_on_schedule).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from hil.errors import LinkTimeout
from hil.protocol import FrameDecoder
from hil.record import open_recording
from hil.session import STATUS_LINK_LOSS, Session, SessionConfig

from conftest import ROOT

DT_NS = 10_000_000


def run(tmp_path, name, cls=Session, **kw):
    kw.setdefault("target", "sim")
    kw.setdefault("scenario", "rect")
    kw.setdefault("seed", 3)
    kw.setdefault("profile", "paper")
    cfg = SessionConfig(record=tmp_path / f"{name}.mcap", **kw)
    session = cls(cfg)
    result = session.run()
    flat = result.flat()
    print(f"\n{name}: " + ", ".join(f"{k}={v}" for k, v in sorted(flat.items())
                                     if k.startswith(("inj_", "fw_", "rig_", "rms_position")) or k == "steps"))
    return session, flat


def firmware_messages(path, kind):
    """(link ns of the chunk, msg) of everything the firmware really sent (the raw rx channel)."""
    dec = FrameDecoder()
    out = []
    for _, _, _, rec in open_recording(path).iter_messages(["/link/rx"]):
        for msg in dec.feed(rec.data):
            if msg.get_type() == kind:
                out.append((rec.link_ns, msg))
    return out


def test_payload_corruption_is_counted_exactly_both_ways(tmp_path, avr_elf):
    # corruption only in payload/CRC bytes, only before the last telemetry: every hit frame is one CRC error
    _, f = run(tmp_path, "payload", duration_s=6.0,
               faults=["corrupt-payload=4e-3@0.5s..4.5s", "rx-corrupt-payload=4e-3@0.5s..4.5s"])
    assert f["inj_corrupted_frames"] > 20 and f["inj_rx_corrupted_frames"] > 20
    assert f["fw_crc_errors"] == f["inj_corrupted_frames"]
    assert f["fw_rejected"] == 0
    assert f["fw_seq_gaps"] == f["inj_corrupted_frames"]         # each rejected frame is one missing seq
    assert f["rig_crc_errors"] == f["inj_rx_corrupted_frames"]
    assert f["rig_rejected"] == 0
    assert f["rig_seq_gaps"] == f["inj_rx_corrupted_frames"]


def test_any_byte_corruption_is_never_accepted(tmp_path, avr_elf):
    _, f = run(tmp_path, "anybyte", duration_s=6.0, faults=["corrupt=4e-3@0.5s..4.5s", "rx-corrupt=4e-3@0.5s..4.5s"])
    body_hits = f["inj_corrupted_frames"] - f["inj_corrupted_header_frames"]
    # header hits may lose sync or read as an unknown id; body hits are CRC errors; nothing gets through
    assert f["fw_crc_errors"] >= body_hits > 10
    assert f["fw_crc_errors"] + f["fw_rejected"] >= f["inj_corrupted_frames"] - f["inj_corrupted_header_frames"]
    assert f["fw_seq_gaps"] >= f["inj_corrupted_frames"]
    rx_body = f["inj_rx_corrupted_frames"] - f["inj_rx_corrupted_header_frames"]
    assert f["rig_crc_errors"] >= rx_body > 10
    assert f["rig_seq_gaps"] >= f["inj_rx_corrupted_frames"]


def test_drops_are_seen_as_sequence_gaps(tmp_path, avr_elf):
    _, f = run(tmp_path, "drop", duration_s=5.0, faults=["drop=0.03@0.5s..4s"])
    assert f["inj_dropped_frames"] > 5
    assert f["fw_seq_gaps"] == f["inj_dropped_frames"] and f["fw_crc_errors"] == 0


def test_delay_is_emulated_time(tmp_path, avr_elf):
    _, clean = run(tmp_path, "nodelay", cls=Session, duration_s=2.0)
    _, late = run(tmp_path, "delay", cls=Session, duration_s=2.0, faults=["delay=2ms"])
    print(f"latency median clean {clean['latency_ms_median']:.3f} ms, delay=2ms {late['latency_ms_median']:.3f} ms")
    assert late["latency_ms_median"] - clean["latency_ms_median"] == pytest.approx(2.0, abs=0.05)
    assert late["rms_position_error_m"] == pytest.approx(clean["rms_position_error_m"], rel=1e-6)


def test_garbage_truncate_dup_complete_and_are_counted(tmp_path, avr_elf):
    _, f = run(tmp_path, "noise", duration_s=4.0, faults=["garbage=0.05", "truncate=0.02", "dup=0.02"])
    assert f["steps"] == 400
    assert f["inj_garbage_bursts"] > 5 and f["inj_truncated_frames"] > 2 and f["inj_duplicated_frames"] > 2
    assert f["fw_crc_errors"] + f["fw_rejected"] >= f["inj_truncated_frames"]


def test_stall_zeroes_torques_within_three_periods_and_control_resumes(tmp_path, avr_elf):
    session, f = run(tmp_path, "stall", duration_s=4.0, faults=["stall=500ms@2s"])
    stall_ns = session.faults.link_ns(2.0)
    acts = firmware_messages(tmp_path / "stall.mcap", "HIL_ACTUATOR")
    loss = [(t, m) for t, m in acts if m.status & STATUS_LINK_LOSS]
    assert loss, "the firmware never reported link loss"
    first = loss[0][0]
    print(f"link loss reported {(first - stall_ns) / 1e6:.2f} ms after the stall began; "
          f"{len(loss)} LINK_LOSS replies")
    assert stall_ns < first <= stall_ns + 3 * DT_NS
    assert all(list(m.torque) == [0.0, 0.0, 0.0, 0.0] for _, m in loss)
    assert 45 <= len(loss) <= 50                                    # one per period of the 500 ms
    after = [t for t, m in acts if t > stall_ns + 500_000_000 and not m.status & STATUS_LINK_LOSS]
    assert after and after[0] <= stall_ns + 500_000_000 + 2 * DT_NS    # control resumes at once
    assert f["fw_link_losses"] == 1 and f["steps"] == 400
    sent = [s.sent_ns for s in session.steps]
    assert max(b - a for a, b in zip(sent, sent[1:])) <= DT_NS + 1_000     # emulated time kept its pace


def test_a_stall_longer_than_the_timeout_ends_the_session_never_hangs(tmp_path, avr_elf):
    # a 500 ms stall of the wire against a 0.3 s timeout: the session ends with LinkTimeout (exit 2)
    cfg = SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=3.0, timeout_s=0.3, faults=["stall=500ms@1s"], record=tmp_path / "s.mcap")
    s = Session(cfg)
    with pytest.raises(LinkTimeout, match="nothing from the firmware for 0.3 s") as exc:
        s.run()
    assert exc.value.fix
    from hil.record.output import partial_name   # a failed session keeps its recording beside the name
    assert not (tmp_path / "s.mcap").exists() and "kept in" in exc.value.__notes__[0]
    assert open_recording(partial_name(tmp_path / "s.mcap")).truncated is False


def test_mixed_faults_keep_tracking_within_twice_clean(tmp_path, avr_elf):
    _, clean = run(tmp_path, "clean", duration_s=25.0, seed=1)
    _, bad = run(tmp_path, "mixed", duration_s=25.0, seed=1, faults=["corrupt=1e-3", "drop=0.01", "jitter=2ms"])
    print(f"rms clean {clean['rms_position_error_m']:.5f} m, faulted {bad['rms_position_error_m']:.5f} m")
    assert bad["steps"] == clean["steps"] == 2500
    assert bad["rms_position_error_m"] <= 2 * clean["rms_position_error_m"]


def test_rig_side_faults_keep_tracking_within_twice_clean(tmp_path, avr_elf):
    # what the rig controls (lost replies, jitter, delay) costs little: tracking holds
    _, clean = run(tmp_path, "clean", duration_s=20.0, seed=1)
    _, bad = run(tmp_path, "rxmixed", duration_s=20.0, seed=1,
                 faults=["rx-corrupt=1e-3", "rx-drop=0.01", "jitter=2ms", "rx-jitter=1ms"])
    print(f"rms clean {clean['rms_position_error_m']:.5f} m, rig-side faults {bad['rms_position_error_m']:.5f} m")
    assert bad["inj_rx_corrupted_frames"] > 20 and bad["inj_rx_dropped_frames"] > 5
    assert bad["rms_position_error_m"] <= 2 * clean["rms_position_error_m"]


def test_reset_is_detected_and_ends_the_session_cleanly(tmp_path, avr_elf):
    rec = tmp_path / "reset.mcap"
    done = subprocess.run([sys.executable, "-m", "hil", "run", "--profile", "paper", "--target", "sim", "--duration", "4", "--quiet",
                           "--fault", "reset@2s", "--record", str(rec)],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    err = done.stderr.strip().splitlines()
    print(done.stderr)
    assert done.returncode == 1
    assert len(err) == 1 and "reset" in err[0] and "Traceback" not in done.stderr
    r = open_recording(rec)
    assert not r.truncated
    hb = firmware_messages(rec, "HEARTBEAT")
    assert {m.custom_mode for _, m in hb} == {1, 2}
    texts = [p["message"] for _, _, _, p in r.iter_messages(["/events"])]
    assert any("resetting the MCU" in t for t in texts) and any("reset detected" in t for t in texts)


def test_faults_against_the_host_build_hold_bytes_in_wall_time(tmp_path, host_binary):
    _, f = run(tmp_path, "host", cls=Session, target="host", duration_s=1.0, faults=["delay=3ms"])
    assert f["steps"] == 100 and f["inj_delayed_frames"] >= 100
    assert f["latency_ms_median"] >= 3.0
