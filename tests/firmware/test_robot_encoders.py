"""boards/robot/encoder.cpp under simavr: x4 quadrature counts exact over a long random speed profile on all
four wheels at once (edges at exact cycles, as pinmap.toml's phases give them), lost edges noticed when
they come faster than the interrupts, and a stuck channel reported as a sensor fault."""
from __future__ import annotations

import random
import struct

import pytest

from helpers.pin_rig import CMD_READ, F_CPU, PinRig, build_pin_rig

A_PINS = [("D", 2), ("D", 3), ("E", 4), ("E", 5)]
B_PINS = [("B", 0), ("B", 1), ("B", 2), ("B", 3)]
PHASES = [(0, 0), (1, 0), (1, 1), (0, 1)]          # count mod 4 -> (A, B): forward, A leads B
START = 200_000                                     # after the firmware's boot (board_init at ~80 k cycles)
BOARD_SENSORS_READ, BOARD_DRIVER_FAULT = 1, 4
ROBOT_FAULT_ENC_STUCK = 1


@pytest.fixture(scope="module")
def rig_exe(tmp_path_factory):
    return build_pin_rig(tmp_path_factory.mktemp("pinrig"))


def edges_for(wheel: int, speeds: list[tuple[int, float]], end: int) -> tuple[list[tuple[int, str, int, int]], list[tuple[int, int]]]:
    """Edges of one wheel for piecewise-constant speeds [(from_cycle, counts/s)]: one count every
    F_CPU / |v| cycles in the direction of v (a segment starts a period after the previous edge), as
    (cycle, port, bit, value) events and (cycle, count after it) pairs."""
    events, counts = [], []
    count, last = 0, 0
    for k, (c0, v) in enumerate(speeds):
        c1 = speeds[k + 1][0] if k + 1 < len(speeds) else end
        if v == 0.0:
            continue
        period = round(F_CPU / abs(v))
        c = max(c0, last) + period
        while c < c1:
            old = PHASES[count % 4]
            count += 1 if v > 0 else -1
            new = PHASES[count % 4]
            events.append((c, *A_PINS[wheel], new[0]) if old[0] != new[0] else (c, *B_PINS[wheel], new[1]))
            counts.append((c, count))
            last = c
            c += period
    return events, counts


def count_at(counts: list[tuple[int, int]], cycle: int) -> int:
    n = 0
    for c, v in counts:
        if c > cycle:
            break
        n = v
    return n


def test_counts_exact_over_a_long_random_profile(rig_exe):
    rng = random.Random(20)
    end = START + 5 * F_CPU                          # 5 s
    events, per_wheel = [], []
    for w in range(4):
        speeds, c = [], START
        while c < end:
            speeds.append((c, rng.choice([0.0, rng.uniform(-7000.0, 7000.0)])))   # up to 106 rpm at 3960 cpr
            c += rng.randint(F_CPU // 50, F_CPU // 8)
        ev, counts = edges_for(w, speeds, end)
        events += ev
        per_wheel.append(counts)
    assert len(events) > 25_000
    rig = PinRig(rig_exe)
    for e in sorted(events):
        rig.ev(*e)
    checkpoints = sorted(rng.sample(range(START + 100_000, end, 1000), 12)) + [end + 10_000]
    for cp in checkpoints:
        rig.run(cp)
        rig.peek("robot_enc_count", 16)
    rig.peek("robot_enc_lost", 2)
    res = rig.go()
    for cp, raw in zip(checkpoints, res.peeks):
        got = list(struct.unpack("<4i", raw))
        # an edge in the last few hundred cycles before the peek may still be in its interrupt's queue
        want = [count_at(per_wheel[w], cp - 400) for w in range(4)]
        late = [count_at(per_wheel[w], cp) for w in range(4)]
        assert all(g in (a, b) or min(a, b) <= g <= max(a, b) for g, a, b in zip(got, want, late)), (cp, got, want)
    final = list(struct.unpack("<4i", res.peeks[len(checkpoints) - 1]))
    assert final == [per_wheel[w][-1][1] for w in range(4)]
    assert struct.unpack("<H", res.peeks[-1])[0] == 0


def test_edges_faster_than_the_interrupts_are_noticed(rig_exe):
    """A and B of one wheel 4 cycles apart (far above any real rate): the state machine sees both channels
    changed at once and counts the transition as lost instead of guessing a direction."""
    rig = PinRig(rig_exe)
    c, count = START, 0
    for _ in range(200):
        for ch in (0, 1):                          # A then B 4 cycles later: two counts forward
            old, count = PHASES[count % 4], count + 1
            new = PHASES[count % 4]
            port, bit = A_PINS[0] if old[0] != new[0] else B_PINS[0]
            rig.ev(c + 4 * ch, port, bit, new[0] if old[0] != new[0] else new[1])
        c += 5000
    rig.run(c + 5000)
    rig.peek("robot_enc_count", 4)
    rig.peek("robot_enc_lost", 2)
    res = rig.go()
    got = struct.unpack("<i", res.peeks[0])[0]
    lost = struct.unpack("<H", res.peeks[1])[0]
    assert lost > 0
    assert got + 2 * lost == 400                     # every count is either counted or reported lost


def test_stuck_channel_is_a_sensor_fault(rig_exe):
    """Wheel 1's B channel stuck low: its A toggles (the count wobbles +-1) and the next read reports
    ROBOT_FAULT_ENC_STUCK and BOARD_DRIVER_FAULT; a read after healthy motion does not."""
    rig = PinRig(rig_exe)
    # healthy motion on wheel 0 first, then a read
    ev, counts = edges_for(0, [(START, 3000.0)], START + 800_000)
    for e in ev:
        rig.ev(*e)
    rig.command(CMD_READ, 1, START + 800_000)
    rig.peek("t_result", 1)
    rig.peek("t_enc", 16)
    a = 0
    c = START + 1_000_000
    for _ in range(40):                              # wheel 1: A toggles, B never moves
        a ^= 1
        rig.ev(c, *A_PINS[1], a)
        c += 3000
    rig.command(CMD_READ, 2, c + 1000)
    rig.peek("t_result", 1)
    rig.peek("robot_faults_seen", 1)
    res = rig.go()
    ok, enc, bad, seen = res.peeks
    assert ok[0] == BOARD_SENSORS_READ
    assert struct.unpack("<4i", enc)[0] == counts[-1][1]
    assert bad[0] & BOARD_DRIVER_FAULT and bad[0] & BOARD_SENSORS_READ
    assert seen[0] & ROBOT_FAULT_ENC_STUCK
