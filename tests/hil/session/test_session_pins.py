"""`hil run --io pins`: the robot board's build in the loop under simavr, its sensors and motors on pins.

An in-the-loop session (verdict, duties read back from the PWM/direction pins equal to the firmware's
own HIL_ACTUATOR, every IMU read served, rangers fired), `hil replay` bit-exact on the pin traffic, the
same scenario in both modes within a stated tolerance, and the configurations that cannot work refused.
"""

from __future__ import annotations

import shutil

import pytest

from hil.errors import ConfigError
from hil.params import ParamTable
from hil.record import open_recording
from hil.record.pins import read_pin_events, read_pin_records
from hil.replay import ReplayConfig, replay
from hil.session import Session, SessionConfig
from plant import pin_signals as S

PIN_EVENT = 12


@pytest.fixture(scope="module")
def frozen_robot_elf(tmp_path_factory, robot_elf):
    dst = tmp_path_factory.mktemp("fw") / "robot.elf"
    shutil.copy(robot_elf, dst)
    return dst


@pytest.fixture(scope="module")
def pins_recording(tmp_path_factory, frozen_robot_elf):
    path = tmp_path_factory.mktemp("rec") / "pins.mcap"
    result = Session(SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=2.0, record=path,
                                   elf=frozen_robot_elf, profile="robot", io="pins")).run()
    return path, result


def test_pins_session_in_the_loop(pins_recording):
    _, result = pins_recording
    m = result.metrics
    assert result.ok, result.failure
    assert result.identity["board"] == "robot"
    assert m["io"] == "pins" and m["duty_mismatch_periods"] == 0
    assert result.timing["replies"] == 200
    assert m["imu_reads"] >= 200                # one BNO055 read per step (and none skipped)
    assert m["trig_pulses"] >= 2 * 6 * 2        # both groups of three fire every ~32 ms
    assert m["pin_edges_in"] > 1000


def test_pins_recording_replays_bit_exact(pins_recording, frozen_robot_elf, tmp_path):
    src, _ = pins_recording
    out = tmp_path / "replay.mcap"
    replay(ReplayConfig(source=src, target="sim", elf=frozen_robot_elf, out=out))
    a, b = open_recording(src), open_recording(out)
    assert [c for c, _ in read_pin_records(b)] == [c for c, _ in read_pin_records(a)]
    ev0, ev1 = read_pin_events(a), read_pin_events(b)
    # the replay stops after the last byte the firmware sent: the session's input edges applied after
    # that are the only events it does not reach
    assert len(ev1) > 0.98 * len(ev0) and ev1 == ev0[:len(ev1)]
    tail = [ev0[i:i + PIN_EVENT] for i in range(len(ev1), len(ev0), PIN_EVENT)]
    assert all(t[8] == 1 for t in tail)                           # EV_IN only
    act = [m for _, _, _, m in a.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]
    assert act == [m for _, _, _, m in b.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])] and len(act) == 200


def test_same_scenario_in_both_modes_within_tolerance(frozen_robot_elf, avr_elf, monkeypatch):
    """field, robot profile, 4 s: RMS and max position error of the two modes within 0.015 m (measured:
    RMS 0.041 serial, 0.045 pins; max 0.080, 0.086).

    The robot board's battery reading saturates at 14.99 V (divider 3 on ADC0, pinmap.toml) while the
    4S battery sits at 16.3 V; serial mode is given that same reading so the comparison is of the pin
    path itself (the true voltage moves serial mode's RMS error from 0.11 to 0.35 m over 10 s)."""
    import plant.robot_world as rw

    true_mv = rw.RobotSide.battery_mv
    monkeypatch.setattr(rw.RobotSide, "battery_mv", lambda self: S.board_battery_mv(
        S.adc_code(S.battery_pin_mv(true_mv(self), 3.0)), 3))
    runs = {io: Session(SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=4.0,
                                      elf=frozen_robot_elf if io == "pins" else avr_elf, profile="robot",
                                      io=io)).run() for io in ("serial", "pins")}
    assert all(r.ok for r in runs.values())
    for key in ("rms_position_error_m", "max_position_error_m"):
        assert abs(runs["pins"].metrics[key] - runs["serial"].metrics[key]) <= 0.015, (key, runs)


@pytest.mark.parametrize("kw, text", [
    (dict(target="host", profile="robot"), "--target sim"),
    (dict(target="sim", profile="paper"), "--profile robot"),
    (dict(target="sim", profile="robot", io="wires"), "unknown --io"),
])
def test_impossible_pin_sessions_are_refused(kw, text):
    cfg = SessionConfig(scenario="field", duration_s=1.0, **{"io": "pins", **kw})
    with pytest.raises(ConfigError, match=text):
        cfg.validate(ParamTable.load())


SENSOR_FAULT = 128      # HIL_STATUS_SENSOR_FAULT: the robot board's drivers report a fault this step


@pytest.mark.parametrize("fault, least", [("encoder_stuck:0@1.0", 20), ("ranger_silent:3@1.0", 8),
                                          ("imu_nak@1.0", 95)])
def test_faults_at_the_pins_reach_the_firmware(fault, least, frozen_robot_elf):
    """A stuck encoder channel, a ranger that never echoes, an IMU that NAKs, from 1 s on: the board's
    drivers flag HIL_STATUS_SENSOR_FAULT only after it, the session still runs every step."""
    s = Session(SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=2.0, elf=frozen_robot_elf,
                              profile="robot", io="pins", pin_faults=[fault]))
    result = s.run()
    flagged = [st.k for st in s.steps if st.status & SENSOR_FAULT]
    assert result.timing["replies"] == 200
    assert flagged and min(flagged) >= 100 and len(flagged) >= least, flagged


def test_bad_pin_fault_is_refused():
    with pytest.raises(ConfigError, match="bad --pin-fault"):
        SessionConfig(scenario="rect", target="sim", profile="robot", io="pins", pin_faults=["encoder_stuck:7"]).validate(ParamTable.load())
    with pytest.raises(ConfigError, match="needs --io pins"):
        SessionConfig(scenario="rect", target="sim", profile="robot", pin_faults=["imu_nak"]).validate(ParamTable.load())


def test_parts_are_declared_with_their_state_before_boot(pins_recording):
    """The pin declaration and the parts' state (ranges at the start pose, IMU, battery) go to the bridge at
    cycle 0, before the firmware runs: no step reports a fault, the first included, and the rangers'
    first set (pinged during the handshake) holds the ranges at the start pose, as the next set does
    (the robot still at rest), not the no-echo reading of parts not yet told their state."""
    path, _ = pins_recording
    rec = open_recording(path)
    heads = [(c, d[:1]) for c, d in read_pin_records(rec)[:2]]
    assert heads == [(0, b"G"), (0, b"S")]
    act = [m for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]
    assert len(act) == 200 and not any(a["status"] & SENSOR_FAULT for a in act)
    sets = [m for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_BOARD_SENSORS"]) if m["flags"] & 1]
    # a set is both groups, each listened to for the HC-SR04's 60 ms cycle plus the 2 ms gap: 124 ms
    assert sets[0]["time_us"] == 0 and sets[1]["time_us"] <= 130_000
    assert 65535 not in sets[0]["range_mm"]
    # the robot is still at rest (stiction) when set 2 is read; its second group now fires 62 ms in, after the
    # first control periods have drawn new ranger noise (3 mm sigma, 3 mm steps): the same ranges within 4 sigma
    assert all(abs(a - b) <= 12 for a, b in zip(sets[0]["range_mm"], sets[1]["range_mm"]))


def test_pins_session_refuses_a_firmware_that_reads_no_pins(avr_elf, tmp_path):
    """The serial board's ELF takes its sensors from the frames: in pins mode it would track without
    reading a pin, so the session fails at the handshake, and an existing recording stays as it was."""
    from hil.errors import HandshakeError

    rec = tmp_path / "run.mcap"
    rec.write_bytes(b"an earlier recording")
    cfg = SessionConfig(target="sim", scenario="field", profile="robot", io="pins", duration_s=1.0, elf=avr_elf,
                        record=rec, overwrite=True, float64_twin=False)
    with pytest.raises(HandshakeError, match="robot board"):
        Session(cfg).run()
    assert rec.read_bytes() == b"an earlier recording"


def test_serial_session_refuses_the_robot_boards_firmware(frozen_robot_elf):
    """The robot board steps on its pins; over --io serial nothing drives them, so the handshake refuses."""
    from hil.errors import HandshakeError

    cfg = SessionConfig(target="sim", scenario="field", profile="robot", io="serial", duration_s=1.0,
                        elf=frozen_robot_elf, float64_twin=False)
    with pytest.raises(HandshakeError, match="reads its sensors on its pins"):
        Session(cfg).run()
