"""Faults at the pin level with the robot ELF in the loop (the real bridge's pins, hil run --io pins): from
FAULT_US on, the IMU NAKs its address, one ranger never echoes, or every encoder's B channel is stuck; the
firmware reports HIL_STATUS_SENSOR_FAULT in its HIL_ACTUATOR replies then and not before."""
from __future__ import annotations

import shutil

import pytest

from helpers.firmware import BUILD, build_firmware

ROBOT_ELF = BUILD / "robot" / "mecanum_hil_robot.elf"
SENSOR_FAULT = 128
STARTUP_US = 0              # from the first step: the parts are declared before boot (test_robot_in_loop.py)
FAULT_US = 700_000


def _session(tmp_path, monkeypatch, inject):
    """A 1.5 s field session whose pin inputs pass through inject(rig, cycle) from FAULT_US on."""
    from hil.link import pins as P
    from hil.session import Session, SessionConfig
    from hil.session import pins as rig_pins

    build_firmware(BUILD, "robot")
    elf = tmp_path / "robot.elf"
    shutil.copy(ROBOT_ELF, elf)
    send = rig_pins.PinRig.send_period
    state = {"k": 0}

    def faulty(self, cycle, c0, cycles, counts, psi0, psi1, k, imu_regs, ranges_um, battery_pin_mv):
        state["k"] += 1
        on = (state["k"] - 1) * 10_000 >= FAULT_US           # the k-th period starts at (k - 1) x 10 ms
        if on:
            inject(self, P, ranges_um, state)
        send(self, cycle, c0, cycles, counts, psi0, psi1, k, imu_regs, ranges_um, battery_pin_mv)

    monkeypatch.setattr(rig_pins.PinRig, "send_period", faulty)
    path = tmp_path / "run.mcap"
    Session(SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=1.5, record=path, elf=elf,
                          profile="robot", io="pins")).run()
    from hil.record import open_recording

    return [m for _, _, _, m in open_recording(path).iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]


def _check(act, within_us):
    before = [a for a in act if STARTUP_US <= a["time_us"] < FAULT_US]
    after = [a for a in act if a["time_us"] >= FAULT_US + within_us]
    assert before and after
    assert not any(a["status"] & SENSOR_FAULT for a in before)
    assert any(a["status"] & SENSOR_FAULT for a in after)


def test_imu_nak_is_reported(tmp_path, monkeypatch):
    def nak(rig, P, ranges, state):
        if not state.get("sent"):
            state["sent"] = 1
            rig.client.request(b"S" + bytes((2, 0)) + b"n\x01", flush=False)
    act = _session(tmp_path, monkeypatch, nak)
    _check(act, 20_000)
    late = [a for a in act if a["time_us"] >= FAULT_US + 20_000]
    assert all(a["status"] & SENSOR_FAULT for a in late)          # every read NAKs from then on


def test_silent_ranger_is_reported(tmp_path, monkeypatch):
    def silent(rig, P, ranges, state):
        ranges[3] = P.RANGE_SILENT
    act = _session(tmp_path, monkeypatch, silent)
    _check(act, 150_000)                                          # the next full set of both groups


def test_stuck_encoder_channel_is_reported(tmp_path, monkeypatch):
    from plant import pin_signals as S

    edges = S.period_edges

    def stuck(rig, P, ranges, state):
        if not state.get("patched"):
            state["patched"] = 1
            monkeypatch.setattr(S, "period_edges", lambda *a: [e for e in edges(*a) if e[1] == 0])
    act = _session(tmp_path, monkeypatch, stuck)
    _check(act, 30_000)
