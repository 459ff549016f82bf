"""One recording point (issue 13 item 5): raw and decoded messages of the same bytes, and the live
float64 twin fed the frames that went on the wire, so the recorded /reference/step is what
``hil check`` recomputes from /link/tx, bit for bit (real sessions under simavr, real MCAP)."""

from __future__ import annotations

import pytest

from hil import check
from hil.protocol import FrameDecoder
from hil.record import open_recording
from hil.session import Session, SessionConfig
from hil.session import VerdictCriteria

FAULTS = ["corrupt=2e-3", "drop=0.05", "dup=0.05", "delay=1ms", "rx-drop=0.05", "rx-corrupt=1e-3"]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory, avr_elf, bridge_binary):
    tmp = tmp_path_factory.mktemp("rec")
    out = {}
    for name, faults in (("clean", []), ("faulted", FAULTS)):
        path = tmp / f"{name}.mcap"
        res = Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=2.0, seed=4, record=path, faults=faults,
                                    verdict=VerdictCriteria(min_reply_fraction=0.5))).run()
        out[name] = (path, res)
    return out


def payloads(path, topic):
    return [m for _, _, _, m in open_recording(path).iter_messages([topic])]


def decoded_raw(path, topic, kind):
    dec = FrameDecoder()
    return [m for raw in payloads(path, topic) for m in dec.feed(raw.data) if m.get_type() == kind]


@pytest.mark.parametrize("name", ["clean", "faulted"])
def test_recorded_reference_is_checks_recomputation_bit_for_bit(recordings, name):
    path, res = recordings[name]
    recorded = payloads(path, "/reference/step")
    run = check.load_run(path)
    assert len(recorded) >= res.timing["steps"] - 20 > 150
    if not run.losses:
        assert recorded == run.reference
    # the twin steps the reference on the bytes as they go and cannot know of a link loss the firmware's
    # clock declared (hil check learns it from the LINK_LOSS replies and enters it too): fed the same bytes
    # without that knowledge, the check's reference is the twin's bit for bit
    from hil.replay import read_board_sensors, read_tx_records, reference_outputs
    from hil.record import open_recording

    rec = open_recording(path)
    assert recorded == reference_outputs(read_tx_records(rec), read_board_sensors(rec) or None)


def test_decoded_tx_is_what_went_on_the_wire(recordings):
    path, res = recordings["faulted"]
    assert res.link["inj_dropped_frames"] > 0 and res.link["inj_duplicated_frames"] > 0
    wire = [m.time_us for m in decoded_raw(path, "/link/tx", "HIL_SENSOR_FRAME")]
    recorded = [m["time_us"] for m in payloads(path, "/mavlink/tx/HIL_SENSOR_FRAME")]
    assert recorded == wire
    assert len(set(wire)) < res.timing["steps"]            # dropped frames are not in the recording


def test_decoded_rx_is_what_the_firmware_sent(recordings):
    path, res = recordings["faulted"]
    assert res.link["inj_rx_dropped_frames"] > 0
    wire = [list(m.torque) for m in decoded_raw(path, "/link/rx", "HIL_ACTUATOR")]
    recorded = [m["torque"] for m in payloads(path, "/mavlink/rx/HIL_ACTUATOR")]
    assert recorded == wire


def test_without_the_float64_twin_nothing_is_computed_or_recorded(tmp_path, avr_elf):
    import subprocess
    import sys

    from conftest import ROOT

    rec = tmp_path / "notwin.mcap"
    done = subprocess.run([sys.executable, "-m", "hil", "run", "--profile", "paper", "--quiet", "--duration", "0.5", "--no-float64-twin",
                           "--record", str(rec)], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    r = open_recording(rec)
    assert "/reference/step" not in r.channels and r.summary()["/mavlink/tx/HIL_SENSOR_FRAME"].count == 50
    assert r.metadata["hil.session"]["float64_twin"] == "False"


def test_the_session_writes_exactly_the_listed_metadata_keys(tmp_path, avr_elf):
    from hil.record import open_recording
    from hil.session.metadata import SESSION_METADATA_KEYS

    rec = tmp_path / "meta.mcap"
    Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=0.2, record=rec, verdict=VerdictCriteria(min_steps=1))).run()
    written = open_recording(rec).metadata["hil.session"]
    assert sorted(written) == sorted(SESSION_METADATA_KEYS)
