"""The Arduino sketch layout, built against Debian's Arduino AVR core the way arduino-cli builds
arduino:avr:mega (tools/arduino_build.sh), runs the same HIL session under simavr as the bare
avr-libc build: the sketch is a real second build of one core, not a folder nobody compiled."""

from __future__ import annotations

import subprocess

import pytest

from hil.session import Session, SessionConfig

from helpers.firmware import BUILD, build_firmware

SKETCH_ELF = BUILD / "sketch" / "mecanum_hil.elf"


@pytest.fixture(scope="module")
def sketch_elf():
    build_firmware(BUILD, "sketch-elf")
    return SKETCH_ELF


def test_sketch_builds_against_the_arduino_core(sketch_elf):
    out = subprocess.run(["avr-nm", str(sketch_elf)], check=True, capture_output=True, text=True, timeout=120).stdout
    syms = {line.split()[-1]: line.split()[-2] for line in out.splitlines() if len(line.split()) >= 2}
    # Arduino's wiring.c is linked (its Timer0 overflow ISR counts millis), and its main() runs the sketch
    assert "timer0_millis" in syms and "__vector_23" in syms and syms.get("main") == "T"
    # the board layer owns USART0 (vectors 25, 26) and Timer1 (20); HardwareSerial is not linked
    assert {"__vector_25", "__vector_26", "__vector_20"} <= set(syms)
    assert not any("HardwareSerial" in name for name in syms), "HardwareSerial would fight the board for USART0"


def test_sketch_runs_a_session_under_simavr(sketch_elf, bridge_binary):
    cfg = SessionConfig(profile="paper", target="sim", scenario="rect", controller="ah2", uncertainty=0.2, variation="const",
                        duration_s=2.0, seed=3, elf=sketch_elf)
    res = Session(cfg).run()
    assert res.ok
    assert res.timing["steps"] == 200 and res.timing["deadline_misses"] == 0
    assert res.link["crc_errors"] == 0 and res.link["seq_gaps"] == 0
    assert res.identity["board"] == "avr"
    assert 0 < res.timing["step_cycles_max"] <= 20_000
    assert res.reference["ref_torque_max_abs_err"] < 1e-4
    assert res.metrics["rms_position_error_m"] < 0.01
