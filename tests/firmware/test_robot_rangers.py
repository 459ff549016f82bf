"""boards/robot/ranger.cpp under simavr: HC-SR04 triggers (>= 10 us, two groups fired alternately, a group
only once its shared echo lines are low), echo widths measured to the cycle on ICP4/ICP5 and on PB5 (pin
change + Timer1), widths to mm with the part's 58 us/cm, the part's 38 ms no-echo pulse read as 65535, and a
ranger that never answers reported as a sensor fault."""
from __future__ import annotations

import random
import struct

import pytest

from helpers.pin_rig import CMD_READ, PinRig, build_pin_rig

from plant.params import HilConstants

C = HilConstants.from_toml()                # params.toml [constants]: no echo, 2 cm .. 4 m
DELAY = 7_200                      # the module's delay from TRIG falling to ECHO rising (450 us)
GROUPS = ({0, 2, 4}, {1, 3, 5})
BOARD_RANGES_NEW, BOARD_DRIVER_FAULT = 2, 4
ROBOT_FAULT_RANGER_DEAD = 2


@pytest.fixture(scope="module")
def rig_exe(tmp_path_factory):
    return build_pin_rig(tmp_path_factory.mktemp("pinrig"))


def to_mm(cycles: int) -> int:
    """The firmware's rule: mm = cycles / 16 us * 10 / 58, rounded; 0 or beyond 4 m: no echo."""
    if cycles == 0:
        return C.RANGE_NO_ECHO
    mm = (cycles * 5 + 232) // 464
    return C.RANGE_NO_ECHO if mm > C.RANGE_MAX_MM else max(mm, C.RANGE_MIN_MM)


def _widths(rng):
    return [rng.randint(2_400, 371_000) for _ in range(6)]      # 2.6 cm .. 4.0 m


def test_echo_widths_to_the_cycle_and_triggers(rig_exe):
    rng = random.Random(6)
    first, second = _widths(rng), _widths(rng)
    rig = PinRig(rig_exe)
    for i, w in enumerate(first):
        rig.ranger(i, DELAY, w)
    rig.run(2_050_000)   # one full set (boot, 2 ms, then 2 x (60 ms listen + 2 ms gap)): first trigger at
    #                      81,678, the set published at ~2,034,000, set 2's first trigger at 2,066,018
    rig.peek("robot_range_sets", 2)
    rig.peek("robot_echo_cycles", 24)
    for i, w in enumerate(second):                   # PB5's rangers answer 3,000 cycles after the others
        rig.ranger(i, DELAY + (3_000 if i >= 4 else 0), w)
    rig.run(4_300_000)                               # set 2 complete (~4,018,000)
    rig.peek("robot_range_sets", 2)
    rig.peek("robot_echo_cycles", 24)
    res = rig.go()
    sets1, w1, sets2, w2 = res.peeks
    assert struct.unpack("<H", sets1)[0] == 1
    got1, got2 = struct.unpack("<6I", w1), struct.unpack("<6I", w2)
    assert struct.unpack("<H", sets2)[0] >= 2
    assert list(got1[:4]) == first[:4] and list(got2[:4]) == second[:4]   # ICP4 / ICP5: exact to the cycle
    # PB5 (pin change): stamped in PCINT0, so an edge that comes while the capture interrupts of the
    # other two lines run is stamped late by their length (all three rise together in the first set)
    assert all(abs(g - w) <= 400 for g, w in zip(got1[4:], first[4:]))
    assert list(got2[4:]) == second[4:]              # its edges apart from the others': exact
    trigs = res.events("trig")
    assert len(trigs) >= 12
    for i, rise, fall in trigs:
        assert int(fall) - int(rise) >= 160           # >= 10 us at 16 MHz
    # groups alternate, three rangers at once
    fired = {}
    for i, rise, _ in trigs:
        fired.setdefault(int(rise), set()).add(int(i))
    order = [fired[k] for k in sorted(fired)]
    assert all(g in GROUPS for g in order)
    assert all(a != b for a, b in zip(order, order[1:]))
    # the HC-SR04's 60 ms measurement cycle: a group is listened to for 60 ms before the next one fires
    starts = sorted(fired)
    assert all(b - a >= 60 * 16_000 for a, b in zip(starts, starts[1:]))


def test_ranges_in_mm_no_echo_and_dead_ranger(rig_exe):
    """Ranger 1 sends the part's 38 ms pulse (nothing came back: 65535, no fault); ranger 4 never answers
    (65535 and RANGER_DEAD); the others read the part's conversion of their widths."""
    widths = [16_000, 608_000, 150_000, 371_000, 0, 3_000]
    rig = PinRig(rig_exe)
    for i, w in enumerate(widths):
        rig.ranger(i, DELAY, w)
    rig.command(CMD_READ, 1, 2_100_000)   # a whole set: 2 x (60 ms + 2 ms) + 2 ms
    rig.peek("t_result", 1)
    rig.peek("t_range", 12)
    rig.peek("robot_faults_seen", 1)
    res = rig.go()
    result, ranges, seen = res.peeks
    assert result[0] & BOARD_RANGES_NEW
    assert list(struct.unpack("<6H", ranges)) == [to_mm(16_000), C.RANGE_NO_ECHO, to_mm(150_000),
                                                  to_mm(371_000), C.RANGE_NO_ECHO, to_mm(3_000)]
    assert to_mm(16_000) == 172 and to_mm(371_000) == 3998
    assert result[0] & BOARD_DRIVER_FAULT and seen[0] & ROBOT_FAULT_RANGER_DEAD


def test_a_healthy_set_is_no_fault(rig_exe):
    rig = PinRig(rig_exe)
    for i in range(6):
        rig.ranger(i, DELAY, 20_000 + 1000 * i)
    rig.command(CMD_READ, 1, 2_100_000)
    rig.peek("t_result", 1)
    res = rig.go()
    assert res.peeks[0][0] & BOARD_RANGES_NEW and not res.peeks[0][0] & BOARD_DRIVER_FAULT
