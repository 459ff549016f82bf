"""firmware/boards/robot/pins.h names the pins pinmap.toml lists (the map is the one place; the header is its
C mirror), and the map stays within simavr 1.6's limits (PINMAP.md): pin-change inputs on PORTB only,
external interrupts INT2-INT5, input capture on ICP4/ICP5, PWM on 8-bit Fast-PWM-capable outputs, ADC0-7."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BOARD = ROOT / "firmware" / "boards" / "robot"
PINMAP = tomllib.loads((BOARD / "pinmap.toml").read_text())
DEFINES = dict(re.findall(r"^#define (\w+) (\S+)", (BOARD / "pins.h").read_text(), re.M))
INT_PINS = {"D2": 2, "D3": 3, "E4": 4, "E5": 5}
ICP_PINS = {"L0": 4, "L1": 5}
FAST_PWM_8BIT = {"B4": "OC2A", "H6": "OC2B", "G5": "OC0B", "E3": "OC3A"}


def test_encoder_pins_match_the_map():
    assert [DEFINES[f"ENC{w}_A_PIN"][-1] + DEFINES[f"ENC{w}_A_BIT"] for w in range(4)] == PINMAP["encoder"]["a"]
    assert [DEFINES[f"ENC{w}_B_PIN"][-1] + DEFINES[f"ENC{w}_B_BIT"] for w in range(4)] == PINMAP["encoder"]["b"]
    assert int(DEFINES["ENC_B_MASK"], 16) == sum(1 << int(p[1]) for p in PINMAP["encoder"]["b"])
    assert all(p in INT_PINS for p in PINMAP["encoder"]["a"])       # any-edge INT2-5 (INT0/1 are TWI)
    assert all(p[0] == "B" for p in PINMAP["encoder"]["b"])         # PCINT0: PORTB only in simavr 1.6


def test_ranger_pins_match_the_map():
    trig = PINMAP["ranger"]["trig"]
    assert trig == [f"A{int(DEFINES['RANGER_TRIG_BIT0']) + i}" for i in range(6)]
    assert DEFINES["RANGER_TRIG_PORT"] == "PORTA"
    lines = [DEFINES[f"ECHO{k}_PIN"][-1] + DEFINES[f"ECHO{k}_BIT"] for k in range(3)]
    assert PINMAP["ranger"]["echo"] == [lines[i // 2] for i in range(6)]      # ranger i on line i / 2
    assert PINMAP["ranger"]["groups"] == [[0, 2, 4], [1, 3, 5]]              # group g = g, g + 2, g + 4
    assert lines[0] in ICP_PINS and lines[1] in ICP_PINS and lines[2][0] == "B"
    for group in PINMAP["ranger"]["groups"]:                                 # a group's echoes never share
        assert len({PINMAP["ranger"]["echo"][i] for i in group}) == len(group)


def test_motor_pins_match_the_map():
    pwm = [DEFINES[f"MOTOR{w}_PWM_DDR"][-1] + DEFINES[f"MOTOR{w}_PWM_BIT"] for w in range(4)]
    assert pwm == PINMAP["motor"]["pwm"]
    assert all(p in FAST_PWM_8BIT for p in pwm)
    assert DEFINES["MOTOR_DIR_PORT"] == "PORTC"
    assert PINMAP["motor"]["in1"] == [f"C{2 * w}" for w in range(4)]
    assert PINMAP["motor"]["in2"] == [f"C{2 * w + 1}" for w in range(4)]


def test_imu_and_battery_match_the_map():
    assert int(DEFINES["IMU_TWI_ADDR"], 16) == PINMAP["imu"]["address"]
    assert int(DEFINES["BATTERY_ADC_CHANNEL"]) == PINMAP["battery"]["adc_channel"] <= 7   # ADC0-7 only
    assert float(DEFINES["BATTERY_DIVIDER"]) == PINMAP["battery"]["divider"]
    assert int(DEFINES["BATTERY_VREF_MV"]) == PINMAP["battery"]["vref_mv"]


def test_no_pin_is_used_twice():
    used = (PINMAP["encoder"]["a"] + PINMAP["encoder"]["b"] + PINMAP["ranger"]["trig"]
            + sorted(set(PINMAP["ranger"]["echo"])) + PINMAP["motor"]["pwm"] + PINMAP["motor"]["in1"]
            + PINMAP["motor"]["in2"] + ["D0", "D1"])                           # + TWI SCL/SDA
    assert len(used) == len(set(used))
