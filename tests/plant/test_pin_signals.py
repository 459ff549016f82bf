"""What the robot's parts put on the pins (plant.pin_signals): quadrature edges, BNO055 registers, battery."""

from __future__ import annotations

import math
import random

import pytest

from plant import pin_signals as S

# boards/robot/encoder.cpp's x4 table, indexed old << 2 | new with state = A << 1 | B (None: both changed)
QDEC = (0, -1, 1, None, 1, 0, None, -1, -1, None, 0, 1, None, 1, -1, 0)


def decode(edges, start_count):
    """An x4 decoder fed the edges one at a time, as the firmware's ISRs see them."""
    a, b = S.quadrature(start_count)
    count = 0
    for _, ch, level in edges:
        old = a << 1 | b
        if ch == 0:
            a = level
        else:
            b = level
        d = QDEC[old << 2 | (a << 1 | b)]
        assert d is not None and d != 0
        count += d
    return count


def test_counts_exact_over_a_long_random_speed_profile():
    """2,000 periods of a wheel speeding up, reversing and stopping: decoding the edges gives the count
    floor(psi k) at every period end, and each period's edges are strictly increasing and inside it."""
    rng = random.Random(3)
    k = 3960 / (2 * math.pi)
    psi, n, om = 0.0, 0, 0.0
    total = 0
    for _ in range(2000):
        om = max(-12.0, min(12.0, om + rng.uniform(-2, 2)))     # rad/s, up to past the robot's top speed
        psi1 = psi + om * 0.01
        n1 = math.floor(psi1 * k)
        edges = S.period_edges(n, n1, psi, psi1, k, 1_000_000, 160_000)
        assert len(edges) == abs(n1 - n)
        cycles = [c for c, _, _ in edges]
        assert cycles == sorted(set(cycles)) and all(1_000_000 <= c < 1_160_000 for c in cycles)
        total += decode(edges, n)
        psi, n = psi1, n1
        assert total == n


def test_edges_sit_where_psi_crosses_each_count():
    k = 100.0
    edges = S.period_edges(0, 10, 0.0, 0.1, k, 0, 10_000)      # 10 counts evenly over the period
    # count j is reached at j/10 of the period; the last one at its very end, kept inside it
    assert [c for c, _, _ in edges] == [1000, 2000, 3000, 4000, 5000, 6000, 7000, 8000, 9000, 9999]
    # backwards from count 10 to 0: the first boundary crossed is 10 (at the start)
    back = S.period_edges(10, 0, 0.1, 0.0, k, 0, 10_000)
    assert decode(back, 10) == -10


def test_capped_counts_are_spread_evenly():
    """Fewer counts than psi crossed (the plant's edge-rate cap dropped some): still one edge per count."""
    edges = S.period_edges(0, 4, 0.0, 1.0, 100.0, 0, 1000)
    assert [c for c, _, _ in edges] == [125, 375, 625, 875]
    assert decode(edges, 0) == 4


@pytest.mark.parametrize("heading", [0, 1, 12345, 32767, -32768, -1, -16384])
def test_heading_survives_the_registers_as_the_board_reads_it(heading):
    regs = S.bno055_registers((0, 0, 4096), 0, heading, 4096.0, 262.144)
    _, back = S.registers_to_link(regs)
    assert abs(((back - heading + 32768) % 65536) - 32768) <= 6          # 1/16 deg = 11.4 binary LSB
    assert int.from_bytes(regs[4:6], "little", signed=True) == 1000        # 1 g = 1000 mg on ACC_DATA_Z


def test_gyro_round_trip_and_battery_reading():
    for g in (-32768, -1000, -1, 0, 1, 262, 26214, 32767):
        regs = S.bno055_registers((0, 0, 0), g, 0, 4096.0, 262.144)
        back, _ = S.registers_to_link(regs)
        assert abs(back - g) <= 9          # the part's 16 LSB per deg/s is 16.4x coarser than the link's
    pin = S.battery_pin_mv(12_600, 3.0)
    assert pin == 4200
    assert S.adc_code(pin) == 4200 * 1023 // 5000
    assert abs(S.board_battery_mv(S.adc_code(pin), 3) - 12_600) <= 30
