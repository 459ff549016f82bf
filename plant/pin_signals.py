"""What the robot's parts put on the board's pins (pin-level emulation, issue 20): pure functions.

- Quadrature: x4 decoding, count n <-> channel levels (A, B) = (0,0), (1,0), (1,1), (0,1) for n mod 4
  (A leads B going forward, so forward counts up); the edges of one period from the count change,
  at the cycles where the wheel angle (linear over the period) crosses each count boundary.
- BNO055 page-0 registers 0x08..0x1B (ACC_DATA in mg, MAG, GYR_DATA at 16 LSB per deg/s, EUL_HEADING
  at 16 LSB per degree clockwise) from the plant's IMU sample in the link's units.
- HC-SR04: the echo the bridge answers with, as the range (um) the part's us/cm rule gives back.
- Battery: millivolts at the ADC pin through the divider; the ADC code and the board's reading.
And the link units the board derives from those registers (mirrors of boards/robot/imu.cpp and
battery.cpp), so the HIL_SENSOR_FRAME can carry what the board reads on its pins.
"""

from __future__ import annotations

import math
from typing import Sequence

QUAD = ((0, 0), (1, 0), (1, 1), (0, 1))     # (A, B) for count mod 4
IMU_DATA_REG = 0x08
IMU_DATA_LEN = 20                           # 0x08..0x1B


def quadrature(count: int) -> tuple[int, int]:
    """Channel levels (A, B) of an x4-decoded encoder at this count."""
    return QUAD[count % 4]


def period_edges(n0: int, n1: int, psi0: float, psi1: float, k: float, c0: int, cycles: int) -> list[tuple[int, int, int]]:
    """Edges (cycle, channel 0 = A / 1 = B, level) taking the count from n0 to n1 within [c0, c0 + cycles).

    Each count boundary is placed where psi (rad, linear from psi0 to psi1 over the period) crosses it
    (k counts per rad); counts the plant's model dropped (edge rate cap) or a count that does not follow
    psi are spread evenly instead. One edge per count, so the levels always follow ``quadrature``.
    """
    d = n1 - n0
    if d == 0:
        return []
    step = 1 if d > 0 else -1
    out = []
    span = (psi1 - psi0) * k
    follows = abs(span) >= 1e-12 and (math.floor(psi1 * k) - math.floor(psi0 * k)) == d
    last = c0 - 1
    for j in range(abs(d)):
        n = n0 + step * (j + 1)
        if follows:
            boundary = n if step > 0 else n + 1     # the count changes to n where psi k crosses this
            frac = (boundary - psi0 * k) / span
        else:
            frac = (j + 0.5) / abs(d)
        c = c0 + min(cycles - 1, max(0, int(frac * cycles)))
        c = max(c, last + 1)                        # strictly increasing: one edge per cycle at most
        last = c
        old, new = quadrature(n - step), quadrature(n)
        ch = 0 if old[0] != new[0] else 1
        out.append((c, ch, new[ch]))
    return out


def _le16(v: int) -> bytes:
    return (v & 0xFFFF).to_bytes(2, "little")


def bno055_registers(acc_lsb: Sequence[int], gyro_lsb: int, heading_lsb: int, acc_lsb_per_g: float,
                     gyro_lsb_per_dps: float) -> bytes:
    """Registers 0x08..0x1B for one sample given in the link's units (acc LSB per g, gyro LSB per
    deg/s, heading a binary angle counter-clockwise): acc in mg, mag 0, gyro z at 16 LSB per deg/s
    (x, y 0: a planar robot), heading clockwise at 16 LSB per degree."""
    acc_mg = [max(-32768, min(32767, int(math.floor(a * 1000.0 / acc_lsb_per_g + 0.5)))) for a in acc_lsb]
    g16 = max(-32768, min(32767, int(math.floor(gyro_lsb * 16.0 / gyro_lsb_per_dps + 0.5))))
    ccw = heading_lsb % 65536                                   # binary angle, 0..65535
    h16 = (5760 - int(math.floor(ccw * 5760 / 65536 + 0.5))) % 5760
    body = b"".join(_le16(a) for a in acc_mg) + bytes(6) + bytes(4) + _le16(g16) + _le16(h16)
    assert len(body) == IMU_DATA_LEN
    return body


def board_heading(h16: int) -> int:
    """boards/robot imu_heading_to_binary: clockwise 1/16 deg -> the core's int16 binary angle."""
    h = h16 % 5760
    k = 0 if h == 0 else 5760 - h
    v = (k * 1024 + 45) // 90
    return ((v & 0xFFFF) + 32768) % 65536 - 32768


def board_gyro(g16: int) -> int:
    """boards/robot imu_gyro_to_core: 16 LSB per deg/s -> 262.144 LSB per deg/s, rounded half away."""
    n = g16 * 2048
    v = (n + 62) // 125 if n >= 0 else -((-n + 62) // 125)
    return max(-32768, min(32767, v))


def registers_to_link(regs: bytes) -> tuple[int, int]:
    """(gyro_z, heading) in the link's units as the board derives them from registers 0x08..0x1B."""
    g16 = int.from_bytes(regs[16:18], "little", signed=True)
    h16 = int.from_bytes(regs[18:20], "little")
    return board_gyro(g16), board_heading(h16)


def range_um(range_mm: int, no_echo: int) -> int | None:
    """The echo the bridge gives a ranger: the range (um) its reading says; None for no echo."""
    return None if int(range_mm) == int(no_echo) else int(range_mm) * 1000


def battery_pin_mv(battery_mv: int, divider: float) -> int:
    """Millivolts at the ADC pin through the divider."""
    return int(math.floor(battery_mv / divider + 0.5))


def adc_code(pin_mv: int, vref_mv: int = 5000) -> int:
    """The 10-bit conversion of pin_mv against vref as simavr 1.6 gives it: floor(mv * 1023 / vref)
    (the chip: floor(mv * 1024 / vref), at most 1023; tests/tools/test_bridge_pins.py measures it)."""
    return max(0, min(1023, (int(pin_mv) * 1023) // vref_mv))


def board_battery_mv(code: int, divider: int, vref_mv: int = 5000) -> int:
    """boards/robot battery_finish: mV = code * vref * divider / 1024 (truncated)."""
    return (code * vref_mv * divider) >> 10
