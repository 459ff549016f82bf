"""Replaying a recording into the same build gives bit-identical firmware outputs (sim, host), and the
reference replay reproduces the session's float64 outputs."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from hil.record import open_recording
from hil.replay import ReplayConfig, ReplayError, read_tx_records, replay
from hil.session import Session, SessionConfig


def _record(tmp, target, **kw):
    path = tmp / f"src-{target}.mcap"
    Session(SessionConfig(profile="paper", target=target, scenario="rect", controller="ah2", duration_s=2.0, record=path,
                          **kw)).run()
    return path


def _outputs(path):
    rec = open_recording(path)
    rx = b"".join(r.data for _, _, _, r in rec.iter_messages(["/link/rx"]))
    act = [m for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]
    tel = [m for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_TELEMETRY"])]
    return rx, act, tel


@pytest.fixture(scope="module")
def frozen_elf(tmp_path_factory, avr_elf):
    """A private copy of the AVR build: others may rebuild build/avr while the test runs."""
    dst = tmp_path_factory.mktemp("fw") / "mecanum_hil.elf"
    shutil.copy(avr_elf, dst)
    return dst


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory, frozen_elf):
    return _record(tmp_path_factory.mktemp("rec"), "sim", elf=frozen_elf)


def test_sim_replay_is_bit_identical(sim_recording, frozen_elf, tmp_path):
    out = tmp_path / "replay.mcap"
    res = replay(ReplayConfig(source=sim_recording, target="sim", elf=frozen_elf, out=out))
    rx0, act0, tel0 = _outputs(sim_recording)
    rx1, act1, tel1 = _outputs(out)
    assert res.frames_sent == 200 and res.actuators == 200
    assert act1 == act0                      # torques, step_cycles, seq: every field
    assert tel1 == tel0
    assert rx1[:len(rx0)] == rx0 and len(rx1) - len(rx0) < 200
    meta = open_recording(out).metadata["hil.replay"]
    assert meta["source_file"].endswith("src-sim.mcap") and meta["target"] == "sim"


GOLDEN_DIR = Path(__file__).resolve().parents[3] / "recordings" / "golden"


def _raw(path, topic):
    """All raw bytes of one direction and the AVR cycle of each firmware-sent byte."""
    data, cycles, at = bytearray(), [], []
    for _, _, _, r in open_recording(path).iter_messages([topic]):
        data += r.data
        cycles += list(r.cycles or [])
        at.append(r.link_ns)
    return bytes(data), cycles, at


@pytest.mark.parametrize("name", ("rect-h2", "rect-ah2", "field-h2", "field-ah2"))
def test_golden_replay_reproduces_firmware_bytes(name, avr_elf, tmp_path):
    """Every rig->firmware write is replayed at its recorded cycle (a sleeping CPU used to get it one
    cycle late, which moved a telemetry loop_cycles by a whole wake), so the firmware's bytes come back
    bit for bit, each at its recorded cycle."""
    src = GOLDEN_DIR / f"{name}.mcap"
    if not src.exists():
        pytest.fail(f"{src} is missing: run 'make golden'")
    out = tmp_path / "replay.mcap"
    replay(ReplayConfig(source=src, target="sim", elf=avr_elf, out=out))
    rx0, cyc0, _ = _raw(src, "/link/rx")
    rx1, cyc1, _ = _raw(out, "/link/rx")
    assert rx1 == rx0
    assert cyc1 == cyc0
    assert _raw(out, "/link/tx")[2] == _raw(src, "/link/tx")[2]      # each write at its recorded time


def test_tx_records_come_back_in_recorded_order(sim_recording):
    rec = open_recording(sim_recording)
    tx = read_tx_records(rec)
    assert [r.link_ns for r in tx] == sorted(r.link_ns for r in tx)
    assert sum(len(r.data) for r in tx) > 10_000


def test_host_replay_reproduces_host_outputs(tmp_path, host_binary):
    src = _record(tmp_path, "host", host_binary=host_binary)
    out = tmp_path / "replay-host.mcap"
    res = replay(ReplayConfig(source=src, target="host", host_binary=host_binary, out=out))
    _, act0, tel0 = _outputs(src)
    _, act1, tel1 = _outputs(out)
    assert res.actuators == len(act0) == 200
    assert [a["torque"] for a in act1] == [a["torque"] for a in act0]
    assert 0 <= len(tel1) - len(tel0) <= 1      # the replay may also catch the last step's telemetry
    for key in ("lambda_hat", "est_pos", "est_vel"):
        assert [t[key] for t in tel1[:len(tel0)]] == [t[key] for t in tel0]


def test_reference_replay_matches_session_reference(sim_recording, tmp_path):
    out = tmp_path / "replay-ref.mcap"
    res = replay(ReplayConfig(source=sim_recording, target="reference", out=out))
    assert res.reference_steps == 200
    rec0, rec1 = open_recording(sim_recording), open_recording(out)
    s0 = [m for _, _, _, m in rec0.iter_messages(["/reference/step"])]
    s1 = [m for _, _, _, m in rec1.iter_messages(["/reference/step"])]
    assert len(s1) == len(s0)
    # the session fed the reference float64 frames, the replay the float32 bytes on the wire
    worst = max(abs(a - b) for x, y in zip(s0, s1) for a, b in zip(x["torque"], y["torque"]))
    assert worst < 1e-5


def test_replay_rejects_unknown_target(sim_recording):
    with pytest.raises(ReplayError, match="unknown replay target"):
        replay(ReplayConfig(source=sim_recording, target="board"))


def test_replay_rejects_file_without_tx(tmp_path):
    from hil.record import Recorder

    path = tmp_path / "empty.mcap"
    r = Recorder(path, metadata={"target": "sim"})
    r.event(2, "nothing", 0)
    r.close()
    with pytest.raises(ReplayError, match="no /link/tx"):
        replay(ReplayConfig(source=path, target="reference"))
