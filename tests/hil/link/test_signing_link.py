"""MAVLink 2 signed parameter and mode changes: the host firmware built with a key (SIGNING_KEY_FILE)
on a real pty against hil.signing on the rig side; and the key file checks."""
from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from helpers.firmware import HostFirmware, build_firmware, load_dialect, sensor_frame_args

from hil.signing import (KEY_LEN, MessageSigner, SignedFrameEncoder, SigningKeyError, load_key,
                         signing_header, signing_timestamp, write_key)

REJECTED_INDEX = 65535


@pytest.fixture(scope="module")
def signed_build(tmp_path_factory):
    """A host firmware build with a fresh key baked in and REQUIRE_SIGNED=1."""
    build = tmp_path_factory.mktemp("signed_build")
    key_path = build / "link.key"
    key = write_key(key_path)
    build_firmware(build, "host", extra=(f"SIGNING_KEY_FILE={key_path}", "REQUIRE_SIGNED=1"))
    return build / "host" / "mecanum_hil_host", key


@pytest.fixture
def fw(signed_build):
    binary, key = signed_build
    board = HostFirmware.start(load_dialect(), clock="monotonic", binary=binary)
    yield board, key
    assert board.close() == 0


def send(board, msg, signer=None):
    data = signer.pack(msg, board.mav) if signer else msg.pack(board.mav)
    board.mav.seq = (board.mav.seq + 1) % 256
    board.port.write(data)


def counters(board, signer):
    """rejected count from the telemetry a signed HIL_RESET is answered with."""
    send(board, board.mav.hil_reset_encode([0.0, 0.0, 0.0], 0), signer)
    return board.wait_for("HIL_TELEMETRY").rejected


def answered_before(board, signer) -> tuple[list, int]:
    """(every message the firmware sent before answering a signed HIL_RESET sent now, its rejected count).

    The firmware handles its input in order, so the answer to anything sent before is in the list: "nothing
    came back" is bounded by that reply, not by a wall-clock wait that a loaded machine passes vacuously."""
    send(board, board.mav.hil_reset_encode([0.0, 0.0, 0.0], 0), signer)
    before, telemetry = board.until("HIL_TELEMETRY")
    return before, telemetry.rejected


def types(messages) -> set:
    return {m.get_type() for m in messages}


def test_signed_param_set_is_acknowledged(fw):
    board, key = fw
    signer = MessageSigner(key)
    send(board, board.mav.param_set_encode(1, 1, b"TELEM_DIV", 5.0, 9), signer)
    pv = board.wait_for("PARAM_VALUE")
    assert pv.param_id == "TELEM_DIV" and pv.param_value == 5.0 and pv.param_index != REJECTED_INDEX


def test_unsigned_changes_are_rejected_and_counted(fw):
    board, key = fw
    signer = MessageSigner(key)
    before = counters(board, signer)
    send(board, board.mav.param_set_encode(1, 1, b"TELEM_DIV", 7.0, 9))
    send(board, board.mav.hil_reset_encode([1.0, 2.0, 0.5], 0))
    earlier, rejected = answered_before(board, signer)
    assert "PARAM_VALUE" not in types(earlier) and "HIL_TELEMETRY" not in types(earlier)
    assert rejected == before + 2           # the first telemetry is the signed reset's: both unsigned were refused
    assert not [m for m in board.messages(0.3) if m.get_type() in ("PARAM_VALUE", "HIL_TELEMETRY")]
    assert counters(board, signer) == before + 2
    # the unsigned PARAM_SET changed nothing
    send(board, board.mav.param_set_encode(1, 1, b"TELEM_DIV", 7.0, 9), signer)
    assert board.wait_for("PARAM_VALUE").param_value == 7.0


def test_wrong_key_and_replay_are_rejected(fw):
    board, key = fw
    signer = MessageSigner(key)
    before = counters(board, signer)
    wrong = MessageSigner(bytes(b ^ 0x5A for b in key))
    send(board, board.mav.param_set_encode(1, 1, b"TELEM_DIV", 3.0, 9), wrong)
    good = board.mav.param_set_encode(1, 1, b"TELEM_DIV", 4.0, 9)
    data = signer.pack(good, board.mav)
    board.mav.seq = (board.mav.seq + 1) % 256
    board.port.write(data)
    assert board.wait_for("PARAM_VALUE").param_value == 4.0
    board.port.write(data)                 # the same signed frame again: a replay
    earlier, rejected = answered_before(board, signer)
    assert "PARAM_VALUE" not in types(earlier) and rejected == before + 2
    assert not [m for m in board.messages(0.3) if m.get_type() == "PARAM_VALUE"]
    assert counters(board, signer) == before + 2


def test_a_frame_stamped_a_year_ahead_does_not_lock_the_rig_out(fw):
    """The board's signing clock starts at the first accepted timestamp and then follows board
    time; a frame more than 60 s (+1/16 of the time since) ahead of it is refused and moves
    nothing. The old firmware took it as the stream's newest, so every later frame of the rig
    (stamped with the true time) was a "replay" until the board was reset."""
    board, key = fw
    signer = MessageSigner(key)
    before = counters(board, signer)                     # a signed HIL_RESET: the clock starts
    board.mav.signing.timestamp = signing_timestamp() + 365 * 24 * 3600 * 100_000
    send(board, board.mav.param_set_encode(1, 1, b"TELEM_DIV", 9.0, 9), signer)
    board.mav.signing.timestamp = signing_timestamp()    # the rig's clock is right again
    earlier, rejected = answered_before(board, signer)   # a signed reset stamped with the true time: answered
    assert "PARAM_VALUE" not in types(earlier) and rejected == before + 1
    assert not [m for m in board.messages(0.3) if m.get_type() == "PARAM_VALUE"]
    send(board, board.mav.param_set_encode(1, 1, b"TELEM_DIV", 6.0, 9), signer)
    pv = board.wait_for("PARAM_VALUE")
    assert pv.param_value == 6.0 and pv.param_index != REJECTED_INDEX
    assert counters(board, signer) == before + 1


def test_signed_frames_that_need_no_signature_are_dropped(fw):
    """Only PARAM_SET and HIL_RESET are verified; any other signed frame is dropped by its id
    (unhashed: on the AVR a hash is ~345k cycles), even one signed with the right key."""
    board, key = fw
    signer = MessageSigner(key)
    before = counters(board, signer)
    send(board, board.mav.heartbeat_encode(6, 8, 0, 0, 4), signer)
    send(board, board.mav.heartbeat_encode(6, 8, 0, 0, 4), MessageSigner(os.urandom(KEY_LEN)))
    earlier, rejected = answered_before(board, signer)
    assert "HIL_FIRMWARE_INFO" not in types(earlier) and rejected == before + 2
    assert not [m for m in board.messages(0.3) if m.get_type() == "HIL_FIRMWARE_INFO"]
    assert counters(board, signer) == before + 2
    send(board, board.mav.heartbeat_encode(6, 8, 0, 0, 4))          # unsigned: answered
    board.wait_for("HIL_FIRMWARE_INFO")


def test_outputs_that_carry_the_key_are_owner_only(signed_build):
    binary, _ = signed_build
    host = binary.parent
    outputs = [host / "signing_key.h", host / "obj" / "core" / "signing.o", binary]
    assert all(p.exists() for p in outputs)
    loose = [f"{p.name} {p.stat().st_mode & 0o777:04o}" for p in outputs if p.stat().st_mode & 0o077]
    assert not loose, f"readable by group or others: {loose}"


def test_sensor_frames_still_work_unsigned(fw):
    board, key = fw
    send(board, board.mav.hil_reset_encode([0.0, 0.0, 0.0], 0), MessageSigner(key))
    board.wait_for("HIL_TELEMETRY")
    for k in range(3):
        board.mav.hil_sensor_frame_send(*sensor_frame_args(10_000 * (k + 1)))
        t = 10_000 * (k + 1)   # (link-loss actuators in between carry board time instead)
        act = board.wait_for("HIL_ACTUATOR", lambda m, t=t: m.time_us == t)
        assert all(math.isfinite(v) for v in act.torque)


def test_signed_encoder_signs_only_changes(fw):
    board, key = fw
    enc = SignedFrameEncoder(key)
    _, ps = enc.param_set("TELEM_DIV", 2.0)
    _, sf = enc.sensor_frame({"time_us": 1, "desired_pos": [0] * 3, "desired_vel": [0] * 3, "desired_acc": [0] * 3,
                              "enc": [0] * 4, "acc": [0, 0, 4096], "gyro_z": 0, "heading": 0})
    assert ps[2] & 1 and not sf[2] & 1 and enc.counters.frames == 2 and enc.next_seq == 2
    board.port.write(ps)
    assert board.wait_for("PARAM_VALUE").param_value == 2.0


def test_key_file_errors_name_the_fix(tmp_path):
    with pytest.raises(SigningKeyError, match="does not exist.*keygen"):
        load_key(tmp_path / "missing.key")
    short = tmp_path / "short.key"
    short.write_bytes(b"x" * 31)
    short.chmod(0o600)
    with pytest.raises(SigningKeyError, match="31 bytes.*exactly 32"):
        load_key(short)
    loose = tmp_path / "loose.key"
    loose.write_bytes(os.urandom(KEY_LEN))
    loose.chmod(0o644)
    with pytest.raises(SigningKeyError, match="chmod 600"):
        load_key(loose)
    good = tmp_path / "good.key"
    key = write_key(good)
    assert load_key(good) == key and (good.stat().st_mode & 0o777) == 0o600
    with pytest.raises(SigningKeyError, match="already exists"):
        write_key(good)


def test_header_has_the_key_only_when_given():
    assert "MH_SIGNING_KEY_PRESENT 0" in signing_header(None, True)
    text = signing_header(bytes(range(32)), True)
    assert "MH_REQUIRE_SIGNED 1" in text and "0x1f}" in text
    with pytest.raises(SigningKeyError):
        signing_header(b"short", True)


def test_session_with_the_key_runs_and_without_it_is_refused(signed_build, tmp_path):
    """`hil run --target host --signing-key FILE` against a build that requires signing."""
    from hil.errors import LinkTimeout
    from hil.session import Session, SessionConfig

    binary, key = signed_build
    key_path = tmp_path / "rig.key"
    key_path.write_bytes(key)
    key_path.chmod(0o600)
    res = Session(SessionConfig(profile="paper", scenario="rect", target="host", host_binary=binary, duration_s=0.5, signing_key=key_path,
                                record=tmp_path / "signed.mcap")).run()
    assert res.ok and res.timing["steps"] == 50 and res.link["fw_rejected"] == 0
    with pytest.raises(LinkTimeout, match="PARAM_VALUE acknowledging"):
        Session(SessionConfig(profile="paper", scenario="rect", target="host", host_binary=binary, duration_s=0.5, timeout_s=1.0)).run()
