"""The host build of the firmware on a real pseudo-terminal, driven by pymavlink through pyserial:
handshake, control steps, parameters, garbage on the wire and the link-loss failsafe."""
from __future__ import annotations

from hil import dialect as hil_dialect
import math
import random
import zlib

import pytest

from helpers.firmware import DIALECT_XML, HostFirmware, build_firmware, load_dialect, sensor_frame_args
from plant.params import param_specs
from plant.wire import HilStatus

STATUS_ACTIVE, STATUS_LINK_LOSS = int(HilStatus.ACTIVE), int(HilStatus.LINK_LOSS)
N_PARAMS = len(param_specs())   # the [[param]] tables of firmware/params.toml


@pytest.fixture(scope="module")
def dialect(tmp_path_factory):
    build_firmware()
    return load_dialect(tmp_path_factory.mktemp("dialect"))


@pytest.fixture
def fw(dialect):
    """A fresh host firmware (monotonic clock) per test; checks it exits 0 when the pty closes."""
    board = HostFirmware.start(dialect, clock="monotonic")
    yield board
    assert board.close() == 0


@pytest.fixture
def fw_frame(dialect):
    board = HostFirmware.start(dialect, clock="frame")
    yield board
    assert board.close() == 0


def test_heartbeat_is_answered_with_firmware_info(fw):
    fw.mav.heartbeat_send(6, 8, 0, 0, 0)
    info = fw.wait_for("HIL_FIRMWARE_INFO")
    assert info.board == "host"
    assert info.dialect_hash == hil_dialect.dialect_hash()
    assert info.cycle_hz == 1_000_000_000
    assert info.param_count == N_PARAMS
    assert info.fw_version == 100


def test_firmware_sends_its_own_heartbeat(fw):
    hb = fw.wait_for("HEARTBEAT")
    assert hb.get_srcSystem() == 1 and hb.custom_mode >= 1


def test_reset_then_sensor_frame_gives_actuator(fw):
    fw.mav.hil_reset_send([1.0, 5.0, 0.0], 0)
    tel = fw.wait_for("HIL_TELEMETRY")
    assert list(tel.est_pos) == pytest.approx([1.0, 5.0, 0.0])
    assert list(tel.lambda_hat) == pytest.approx([3.1, 0.062, 0.03448], rel=1e-6)
    # reference 0.5 m ahead: the controller pushes forward (positive x force on all wheels)
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(1000, desired_pos=(1.5, 5.0, 0.0)))
    act = fw.wait_for("HIL_ACTUATOR")
    assert act.time_us == 1000 and act.status & STATUS_ACTIVE
    assert all(t > 0 for t in act.torque)
    assert act.mode == 1


def test_telemetry_every_telem_div_steps(fw_frame):
    fw = fw_frame
    fw.mav.param_set_send(1, 1, b"TELEM_DIV", 4.0, 9)
    assert fw.wait_for("PARAM_VALUE").param_index == 22
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    fw.wait_for("HIL_TELEMETRY")
    for k in range(9):
        fw.mav.hil_sensor_frame_send(*sensor_frame_args(10_000 * k))
        fw.wait_for("HIL_ACTUATOR", lambda m, k=k: m.time_us == 10_000 * k)
    fw.mav.heartbeat_send(6, 8, 0, 0, 0)  # a marker: everything before it has been answered
    fw.wait_for("HIL_FIRMWARE_INFO")
    telemetry = [m.time_us for m in fw.messages(0.0) if m.get_type() == "HIL_TELEMETRY"]
    assert telemetry == [30_000, 70_000]  # after steps 4 and 8 of 9


def test_telemetry_waits_one_step_after_hil_ranges(fw_frame):
    """HIL_TELEMETRY never goes out in the period of a HIL_RANGES (the busiest period would carry both): the
    due one goes with the next step, once, even if HIL_RANGES came again; the count restarts from there."""
    fw = fw_frame
    fw.mav.param_set_send(1, 1, b"TELEM_DIV", 4.0, 9)
    assert fw.wait_for("PARAM_VALUE").param_index == 22
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    fw.wait_for("HIL_TELEMETRY")
    for k in range(10):
        if k in (3, 4):  # before the due step 3, and before step 4, which sends it anyway
            fw.mav.hil_ranges_send(10_000 * k, [1000] * 6)
        fw.mav.hil_sensor_frame_send(*sensor_frame_args(10_000 * k))
        fw.wait_for("HIL_ACTUATOR", lambda m, k=k: m.time_us == 10_000 * k)
    fw.mav.heartbeat_send(6, 8, 0, 0, 0)  # a marker: everything before it has been answered
    fw.wait_for("HIL_FIRMWARE_INFO")
    telemetry = [m.time_us for m in fw.messages(0.0) if m.get_type() == "HIL_TELEMETRY"]
    assert telemetry == [40_000, 80_000]  # without the ranges: [30_000, 70_000]


def test_param_set_acknowledged_and_range_checked(fw):
    fw.mav.param_set_send(1, 1, b"BETA", 0.5, 9)
    ok = fw.wait_for("PARAM_VALUE")
    assert (ok.param_id, ok.param_index, ok.param_count) == ("BETA", 2, N_PARAMS)
    assert ok.param_value == pytest.approx(0.5)
    fw.mav.param_set_send(1, 1, b"BETA", 50.0, 9)
    bad = fw.wait_for("PARAM_VALUE")
    assert bad.param_index == 65535 and bad.param_value == pytest.approx(0.5)
    fw.mav.param_set_send(1, 1, b"NOT_A_PARAM", 1.0, 9)
    unknown = fw.wait_for("PARAM_VALUE")
    assert unknown.param_index == 65535 and math.isnan(unknown.param_value)
    fw.mav.param_set_send(1, 1, b"CTRL_MODE", 0.0, 9)
    fw.wait_for("PARAM_VALUE")
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(0))
    assert fw.wait_for("HIL_ACTUATOR").mode == 0


def test_param_request_list_sends_every_parameter(fw):
    fw.mav.param_request_list_send(1, 1)
    seen = {}
    for _ in range(N_PARAMS):
        pv = fw.wait_for("PARAM_VALUE")
        seen[pv.param_index] = pv.param_id
    assert sorted(seen) == list(range(N_PARAMS))
    assert seen[0] == "CTRL_MODE" and seen[23] == "LINK_LOSS_N"


def test_garbage_and_bad_frames_are_counted_and_firmware_keeps_answering(fw_frame):
    fw = fw_frame
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    base = fw.wait_for("HIL_TELEMETRY")
    good = fw.mav.hil_sensor_frame_encode(*sensor_frame_args(5)).pack(fw.mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    unknown_id = bytearray(good)
    unknown_id[7] = 99  # msgid low byte: not in the dialect -> rejected, not a CRC error
    rng = random.Random(7)
    flush = b"\x00" * 300  # ends whatever frame the parser is in (payloads are at most 66 B)
    fw.port.write(bytes(rng.randrange(256) for _ in range(3000)) + flush)  # noise, STX bytes included
    fw.port.write(bytes(bad_crc))
    fw.port.write(bytes(unknown_id))
    fw.port.write(b"\xfd\xff" + flush)  # declared length 255 > any dialect message
    fw.port.write(good[:30] + flush)    # truncated frame: its CRC fails on the filler bytes
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(1234))
    act = fw.wait_for("HIL_ACTUATOR", lambda m: m.time_us == 1234)
    assert act.status & STATUS_ACTIVE
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    tel = fw.wait_for("HIL_TELEMETRY")
    assert tel.crc_errors - base.crc_errors >= 2   # bad CRC + truncated
    assert tel.rejected - base.rejected >= 2       # unknown id + over-long
    assert tel.frames_ok - base.frames_ok >= 2


def test_seq_gaps_counted(fw_frame):
    fw = fw_frame
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    base = fw.wait_for("HIL_TELEMETRY")
    fw.mav.seq = (fw.mav.seq + 5) % 256  # skip five sequence numbers
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    tel = fw.wait_for("HIL_TELEMETRY")
    assert tel.seq_gaps - base.seq_gaps == 5


def test_duplicated_frame_is_no_gap_and_runs_no_second_step(fw_frame):
    """The same sensor frame twice on the wire: no 255 seq gaps, no second HIL_ACTUATOR (ignored)."""
    fw = fw_frame
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    base = fw.wait_for("HIL_TELEMETRY")
    frame = fw.mav.hil_sensor_frame_encode(*sensor_frame_args(10_000, desired_pos=(0.1, 0.0, 0.0)))
    wire = frame.pack(fw.mav)
    fw.port.write(wire + wire)                 # the same bytes twice: equal seq, id and CRC
    fw.mav.seq = (fw.mav.seq + 1) % 256
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(20_000))
    fw.wait_for("HIL_ACTUATOR", lambda m: m.time_us == 20_000)
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    tel = fw.wait_for("HIL_TELEMETRY")
    actuators = [m.time_us for m in fw.messages(0.0) if m.get_type() == "HIL_ACTUATOR"]
    assert tel.seq_gaps == base.seq_gaps, f"a duplicate counted {tel.seq_gaps - base.seq_gaps} gaps"
    assert tel.frames_ok - base.frames_ok == 4     # both copies pass framing and CRC
    assert actuators.count(10_000) == 1, f"{actuators.count(10_000)} replies to one frame sent twice"


def test_host_boot_id_differs_per_start(dialect):
    """HEARTBEAT.custom_mode on the host is a boot id: two starts report different values."""
    ids = []
    for _ in range(2):
        board = HostFirmware.start(dialect, clock="monotonic")
        ids.append(board.wait_for("HEARTBEAT").custom_mode)
        assert board.close() == 0
    assert ids[0] != ids[1] and 0 not in ids


def test_non_finite_reference_is_rejected_without_a_step(fw_frame):
    fw = fw_frame
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    base = fw.wait_for("HIL_TELEMETRY")
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(77, desired_pos=(float("nan"), 0.0, 0.0)))
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(78))
    act = fw.wait_for("HIL_ACTUATOR")
    assert act.time_us == 78 and all(math.isfinite(t) for t in act.torque)
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    assert fw.wait_for("HIL_TELEMETRY").rejected == base.rejected + 1


def test_link_loss_zeroes_torque_and_a_frame_resumes(fw):
    fw.mav.param_set_send(1, 1, b"TELEM_DIV", 1.0, 9)  # telemetry with every step
    fw.wait_for("PARAM_VALUE")
    fw.mav.hil_reset_send([0.0, 0.0, 0.0], 0)
    fw.wait_for("HIL_TELEMETRY")
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(0, desired_pos=(1.0, 0.0, 0.0)))
    first = fw.wait_for("HIL_ACTUATOR")
    assert first.status & STATUS_ACTIVE and any(t != 0 for t in first.torque)
    # no more frames: after > 3 periods (30 ms of real time) unprompted zero-torque replies
    lost = fw.wait_for("HIL_ACTUATOR", lambda m: m.status & STATUS_LINK_LOSS)
    assert list(lost.torque) == [0.0, 0.0, 0.0, 0.0]
    assert lost.frame_seq == first.frame_seq
    again = fw.wait_for("HIL_ACTUATOR", lambda m: m.status & STATUS_LINK_LOSS)
    assert again.time_us > lost.time_us
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(500_000, desired_pos=(1.0, 0.0, 0.0)))
    resumed = fw.wait_for("HIL_ACTUATOR", lambda m: m.time_us == 500_000)
    assert resumed.status & STATUS_ACTIVE and not resumed.status & STATUS_LINK_LOSS
    tel = fw.wait_for("HIL_TELEMETRY", lambda m: m.time_us == 500_000)
    assert tel.link_losses == 1  # one episode, however many zero-torque replies it sent


def test_frame_clock_never_trips_link_loss(fw_frame):
    fw = fw_frame
    fw.mav.hil_sensor_frame_send(*sensor_frame_args(0))
    fw.wait_for("HIL_ACTUATOR")
    later = fw.messages(0.2)
    assert not [m for m in later if m.get_type() == "HIL_ACTUATOR"]
