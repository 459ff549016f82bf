"""boards/robot imu.cpp, motor_pwm.cpp, battery.cpp under simavr: the BNO055 set-up writes and the 20-byte
data read byte for byte on the TWI (interrupt-driven; simavr's SLA+W status 0x28 accepted), the registers'
units converted to the core's, an IMU that NAKs reported as a fault, signed duties to OCR / compare output /
IN1-IN2 exactly, the battery from ADC0 through the divider."""
from __future__ import annotations

import random
import struct

import pytest

from helpers.pin_rig import CMD_PWM, CMD_READ, PinRig, build_pin_rig

BOARD_SENSORS_READ, BOARD_DRIVER_FAULT = 1, 4
ROBOT_FAULT_IMU_NAK = 4
IMU_W, IMU_R = 0x28 << 1, (0x28 << 1) | 1
# data-space addresses (ATmega2560): OCR2A, OCR2B, OCR0B, OCR3AL, TCCR2A, TCCR0A, TCCR3A, PORTC, ADCL
OCR2A, OCR2B, OCR0B, OCR3AL = 0xB3, 0xB4, 0x48, 0x98
TCCR2A, TCCR0A, TCCR3A, PORTC, ADCL = 0xB0, 0x44, 0x90, 0x28, 0x78
COM2A1, COM2B1, COM0B1, COM3A1 = 0x80, 0x20, 0x20, 0x80


@pytest.fixture(scope="module")
def rig_exe(tmp_path_factory):
    return build_pin_rig(tmp_path_factory.mktemp("pinrig"))


def heading_to_binary(reg: int) -> int:
    """Clockwise 1/16 deg -> counter-clockwise binary angle (65536 per turn), as int16."""
    k = (5760 - reg % 5760) % 5760
    n = round(k * 65536 / 5760) & 0xFFFF
    return n - 65536 if n >= 32768 else n


def gyro_to_core(reg: int) -> int:
    v = reg * 2048 / 125
    n = int(abs(v) + 0.5) * (1 if v >= 0 else -1)
    return max(-32768, min(32767, n))


def healthy_rangers(rig: PinRig) -> None:
    """Every ranger answers (a silent one would be a fault of its own in the reads' status)."""
    for i in range(6):
        rig.ranger(i, 7_200, 20_000)


def twi_log(res) -> list[tuple[str, ...]]:
    return [tuple(e) for e in res.events("twi")]


def test_imu_setup_and_reads_byte_for_byte(rig_exe):
    rng = random.Random(14)
    samples = []
    rig = PinRig(rig_exe)
    healthy_rangers(rig)
    at = 200_000
    for seq in range(1, 9):
        regs = bytearray(rng.randbytes(20))
        heading = rng.randrange(5760)
        regs[18:20] = struct.pack("<H", heading)
        rig.imu_regs(0x08, bytes(regs))
        rig.command(CMD_READ, seq, at)
        rig.peek("t_result", 1)
        rig.peek("t_gyro", 2)
        rig.peek("t_heading", 2)
        samples.append(bytes(regs))
        at += 200_000
    res = rig.go()
    log = twi_log(res)
    # boot: UNIT_SEL = 0x01 (mg), OPR_MODE = 0x08 (IMU), then per read: reg 0x08, repeated START, 20 bytes
    setup = [("S", f"{IMU_W:02x}"), ("W", "3b"), ("W", "01"), ("P",), ("S", f"{IMU_W:02x}"), ("W", "3d"),
             ("W", "08"), ("P",)]
    assert log[:8] == setup
    reads = log[8:]
    per = 2 + 1 + 20 + 1
    assert len(reads) == per * len(samples)
    for k, regs in enumerate(samples):
        t = reads[k * per:(k + 1) * per]
        assert t[:3] == [("S", f"{IMU_W:02x}"), ("W", "08"), ("S", f"{IMU_R:02x}")]
        assert bytes(int(x[1], 16) for x in t[3:23]) == regs
        assert t[23] == ("P",)
    for k, regs in enumerate(samples):
        result, gyro, heading = res.peeks[3 * k:3 * k + 3]
        assert result[0] & (BOARD_SENSORS_READ | BOARD_DRIVER_FAULT) == BOARD_SENSORS_READ
        gz = struct.unpack("<h", regs[16:18])[0]
        assert struct.unpack("<h", gyro)[0] == gyro_to_core(gz)
        assert struct.unpack("<h", heading)[0] == heading_to_binary(struct.unpack("<H", regs[18:20])[0])


def test_heading_conversion_matches_the_plant_quantisation():
    """A 1/16-degree heading k (counter-clockwise) is the plant's serial-mode value round(k * 512 / 45)."""
    for k in range(-2880, 2880):
        reg = (-k) % 5760                               # the part's clockwise register
        plant = ((int(k * 512 / 45 + (0.5 if k >= 0 else -0.5)) + 32768) & 0xFFFF) - 32768
        assert heading_to_binary(reg) == plant


def test_imu_that_naks_is_a_fault_and_the_last_sample_stays(rig_exe):
    rig = PinRig(rig_exe)
    healthy_rangers(rig)
    regs = bytearray(20)
    regs[16:20] = struct.pack("<hH", 160, 1440)         # 10 deg/s, 90 deg clockwise
    rig.imu_regs(0x08, bytes(regs))
    rig.command(CMD_READ, 1, 200_000)
    rig.peek("t_result", 1)
    rig.imu_nak(True)
    rig.command(CMD_READ, 2, 400_000)
    rig.peek("t_result", 1)
    rig.peek("t_heading", 2)
    rig.peek("robot_faults_seen", 1)
    rig.imu_nak(False)
    rig.command(CMD_READ, 3, 600_000)
    rig.peek("t_result", 1)
    res = rig.go()
    ok, nak, heading, seen, again = res.peeks
    fault = BOARD_SENSORS_READ | BOARD_DRIVER_FAULT
    assert ok[0] & fault == BOARD_SENSORS_READ
    assert nak[0] & fault == fault and seen[0] == ROBOT_FAULT_IMU_NAK
    assert struct.unpack("<h", heading)[0] == heading_to_binary(1440) == -16384
    assert again[0] & fault == BOARD_SENSORS_READ


def test_pwm_duty_and_direction_exact(rig_exe):
    rng = random.Random(4)
    cases = [[0, 0, 0, 0], [255, -255, 1, -1]] + [[rng.randint(-255, 255) for _ in range(4)] for _ in range(10)]
    rig = PinRig(rig_exe)
    at = 200_000
    for seq, duty in enumerate(cases, start=1):
        rig.poke("t_duty", struct.pack("<4h", *duty))
        rig.command(CMD_PWM, seq, at)
        for addr in (OCR2A, OCR2B, OCR0B, OCR3AL, TCCR2A, TCCR0A, TCCR3A, PORTC):
            rig.peek(addr, 1)
        at += 100_000
    res = rig.go()
    for k, duty in enumerate(cases):
        p = [b[0] for b in res.peeks[8 * k:8 * k + 8]]
        assert p[:4] == [abs(d) for d in duty]
        com = [bool(p[4] & COM2A1), bool(p[4] & COM2B1), bool(p[5] & COM0B1), bool(p[6] & COM3A1)]
        assert com == [d != 0 for d in duty]
        dirs = 0
        for w, d in enumerate(duty):
            dirs |= (1 << 2 * w) if d > 0 else (2 << 2 * w) if d < 0 else 0
        assert p[7] == dirs
        assert p[4] & 0x03 == 0x03 and p[5] & 0x03 == 0x03 and p[6] & 0x03 == 0x01   # Fast PWM 8-bit


@pytest.mark.parametrize("mv", (4200, 4075, 3000))        # 16.8 V full, 16.3 V, the 12 V cutoff, after the /4
def test_battery_through_the_divider(rig_exe, mv):
    rig = PinRig(rig_exe)
    rig.adc(0, mv)
    rig.command(CMD_READ, 1, 200_000)
    rig.peek("t_batt", 2)
    rig.peek(ADCL, 2)
    res = rig.go()
    batt = struct.unpack("<H", res.peeks[0])[0]
    adc = struct.unpack("<H", res.peeks[1])[0]
    assert adc == mv * 1023 // 5000                     # simavr 1.6 scales by 1023 (the chip: 1024): PINMAP.md
    assert batt == adc * 20000 // 1024                  # the firmware's: 5 V reference, divider 4
    assert abs(batt - 4 * mv) <= 40                     # one LSB (19.5 mV) plus simavr's 1023/1024


def test_imu_absent_at_boot_is_configured_when_it_answers(rig_exe):
    """The part NAKs at boot (not up yet): the first read reports the fault, and the next read, with the
    part answering, writes UNIT_SEL and OPR_MODE before its data read."""
    rig = PinRig(rig_exe)
    healthy_rangers(rig)
    rig.imu_nak(True)
    rig.command(CMD_READ, 1, 200_000)
    rig.peek("t_result", 1)
    rig.imu_nak(False)
    rig.command(CMD_READ, 2, 400_000)
    rig.peek("t_result", 1)
    res = rig.go()
    fault = BOARD_SENSORS_READ | BOARD_DRIVER_FAULT
    assert res.peeks[0][0] & fault == fault and res.peeks[1][0] & fault == BOARD_SENSORS_READ
    log = twi_log(res)
    acked = [t for t in log if t[0] == "W"]
    assert acked[:4] == [("W", "3b"), ("W", "01"), ("W", "3d"), ("W", "08")]
    assert acked[4] == ("W", "08") and log[-1] == ("P",)
