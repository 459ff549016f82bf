"""The bridge's pin emulation (tools/simavr_bridge/pins.c) against testfw_pins.elf under real simavr.

Edges at their cycles through one timer per pin, input capture latched at the edge's cycle, HC-SR04
echo widths, the TWI slave byte for byte, OCR writes with their cycle, the ADC, simavr 1.6's pull-up
re-raise kept off driven pins, and the pin traffic identical in two runs.
"""

from __future__ import annotations

import random
import struct
import subprocess

import pytest

from hil.link import pins as P
from hil.link.bridge import BridgeClient, BridgeConfig
from hil.link.errors import BridgeDied
from hil.paths import TEST_FIRMWARE_DIR, make_bridge
from plant.pin_signals import adc_code

PINS_FW = TEST_FIRMWARE_DIR / "testfw_pins.elf"
F = 16_000_000
ECHO_DELAY = 7360          # cycles from TRIG's falling edge to ECHO (460 us)
TIMEOUT = 608_000          # the no-echo pulse (38 ms)
NS_PER_CM = 58_300
OCR2A = 0xB3


@pytest.fixture(scope="module", autouse=True)
def built():
    make_bridge()


class Rig:
    """testfw_pins.elf with D2, B0, L0 (ICP4), D3 driven, C0 (sync) watched, a ranger on A0 -> L0."""

    def __init__(self):
        self.br = BridgeClient(BridgeConfig(elf=PINS_FW))
        cfg = P.PinConfig()
        self.int2 = cfg.driven_input("D2", 0)
        self.pcint = cfg.driven_input("B0", 1)
        self.icp = cfg.driven_input("L0", 0)
        self.spare = cfg.driven_input("D3", 0)
        cfg.watched_output("C0")
        self.ranger = cfg.ranger("A0", self.icp)
        self.ocr = cfg.watched_register(OCR2A)
        # more watched registers than simavr 1.6's write muxer has slots (it aborts at the fifth or so):
        # TCCR2A, OCR2B, OCR0B, TCCR0A, OCR3AL, TCCR3A, TCCR1B (Timer1 counts on: its handler still runs)
        for addr in (0xB0, 0xB4, 0x48, 0x44, 0x98, 0x90, 0x81):
            cfg.watched_register(addr)
        cfg.ranger_timing(ECHO_DELAY, TIMEOUT, 160, NS_PER_CM)
        cfg.twi_slave(0x28)
        P.configure(self.br, cfg)
        reply = self.br.run(40_000)
        assert reply.rx == b"B"
        self.cycle = reply.cycle
        self.events = P.collect(self.br)
        # the sync marker: Timer1 started a fixed few instructions before PC0 went high
        self.sync = next(e.cycle for e in self.events if e.kind == P.EV_OUT and e.value == 1)

    def edges(self, edges):
        self.br.request(P.encode_edges(edges), flush=False)

    def state(self, s: P.StateRecords):
        self.br.request(s.encode(), flush=False)

    def run(self, until):
        reply = self.br.run(until)
        self.cycle = reply.cycle
        new = P.collect(self.br)
        self.events += new
        return reply, new

    def command(self, data: bytes, n_reply: int) -> bytes:
        """Send a UART command, run until its n_reply bytes came back."""
        self.br.queue_tx(data)
        got = b""
        for _ in range(200):
            reply, _ = self.run(self.cycle + 20_000)
            got += reply.rx
            if len(got) >= n_reply:
                break
        assert len(got) == n_reply, got
        return got

    def stamps(self):
        """The firmware's stamps since the last dump: (u16 stamp, tag)."""
        self.br.queue_tx(b"D")
        got = b""
        for _ in range(400):
            reply, _ = self.run(self.cycle + 20_000)
            got += reply.rx
            if got and len(got) >= 1 + 3 * got[0]:
                break
        n = got[0]
        assert len(got) == 1 + 3 * n
        return [struct.unpack_from("<HB", got, 1 + 3 * i) for i in range(n)]

    def close(self):
        self.br.close()


def toggles(rng, start, n, pin, level, gap=(400, 700)):
    out, t = [], start
    for _ in range(n):
        t += rng.randrange(*gap)
        level ^= 1
        out.append((t, pin, level))
    return out, t


def test_edges_reach_the_firmware_at_their_cycle():
    """Every edge is applied at its cycle (+1: simavr lands a sleeping CPU one cycle past a timer)
    and each ISR's TCNT1 stamp sits at one fixed distance from the scheduled cycle."""
    rig = Rig()
    rng = random.Random(20)
    edges, t, level = [], rig.cycle + 500, {rig.int2: 0, rig.pcint: 1}
    for k in range(120):       # one pin or the other, 400-700 cycles apart: the CPU sleeps at each edge
        pin = rng.choice((rig.int2, rig.pcint))
        t += rng.randrange(400, 700)
        level[pin] ^= 1
        edges.append((t, pin, level[pin]))
    rig.edges(edges)
    _, ev = rig.run(t + 2000)
    applied = [(e.cycle, e.id, e.value) for e in ev if e.kind == P.EV_IN]
    assert len(applied) == len(edges)
    assert sorted((c - ec, i, lv) for (c, i, lv), (ec, _, _) in zip(applied, edges)) == \
        sorted((1, i, lv) for _, i, lv in edges)
    stamps = rig.stamps()
    rig.close()
    assert len(stamps) == len(edges)
    offsets = {}
    for (stamp, tag), (c, pin, level) in zip(stamps, edges):
        assert tag & 1 == level and tag & 0xF0 == (0x20 if pin == rig.int2 else 0x10)
        offsets.setdefault(pin, set()).add((stamp - (c - rig.sync)) % 65536)
    assert all(len(v) == 1 for v in offsets.values()), offsets
    assert all(0 < next(iter(v)) < 120 for v in offsets.values()), offsets


def test_input_capture_latched_at_the_edge_cycle_even_while_the_cpu_is_busy():
    """ICP4 edges falling while other ISRs run (multi-cycle instructions) or while asleep: ICR4 is
    the Timer4 count at the scheduled cycle (one fixed offset), not where simavr got to the edge."""
    rig = Rig()
    rng = random.Random(4)
    icp, t = toggles(rng, rig.cycle + 500, 100, rig.icp, 0, gap=(600, 900))
    # INT2 edges 0-40 cycles before each capture edge: its ISR is running when the capture comes
    busy = [(c - rng.randrange(0, 40), rig.int2, k % 2 ^ 1) for k, (c, _, _) in enumerate(icp)]
    rig.edges(sorted(icp + busy))
    _, ev = rig.run(t + 2000)
    late = {e.cycle - c for e, (c, _, _) in zip([e for e in ev if e.kind == P.EV_IN and e.id == rig.icp], icp)}
    assert len(late) > 1, "the test should land capture edges at different distances from an instruction boundary"
    caps = [(s, tag) for s, tag in rig.stamps() if tag & 0x40]
    rig.close()
    assert len(caps) == len(icp)
    assert [tag & 1 for _, tag in caps] == [lv for _, _, lv in icp]     # rising, falling, ...
    assert len({(s - c) % 65536 for (s, _), (c, _, _) in zip(caps, icp)}) == 1


def test_many_edges_per_period_through_one_timer_per_pin():
    """800 edges on four pins in one request and one run: simavr's 64-slot timer pool would overflow
    with a timer per edge; every edge is applied, in order, at its cycle or within one instruction."""
    rig = Rig()
    rng = random.Random(8)
    edges, end = [], rig.cycle
    for pin, level in ((rig.int2, 0), (rig.pcint, 1), (rig.icp, 0), (rig.spare, 0)):
        e, t = toggles(rng, rig.cycle + 300, 200, pin, level, gap=(300, 2000))
        edges += e
        end = max(end, t)
    rig.edges(edges)
    reply, ev = rig.run(end + 1000)
    rig.close()
    assert reply.state in ("sleeping", "running")
    for pin in (rig.int2, rig.pcint, rig.icp, rig.spare):
        want = [(c, lv) for c, p, lv in edges if p == pin]
        got = [(e.cycle, e.value) for e in ev if e.kind == P.EV_IN and e.id == pin]
        assert [lv for _, lv in got] == [lv for _, lv in want]
        assert all(0 <= g - w <= 4 for (g, _), (w, _) in zip(got, want))


def calibrate_icp(rig):
    """Timer4's count minus the cycle, from one driven pulse on L0 (captured exactly, see above)."""
    c = rig.cycle + 1000
    rig.edges([(c, rig.icp, 1), (c + 500, rig.icp, 0)])
    rig.run(c + 2000)
    (s1, _), (s2, _) = rig.stamps()
    assert (s2 - s1) % 65536 == 500
    return (s1 - c) % 65536


def trig(rig, width):
    """A TRIG pulse of at least width cycles; returns the TRIG event the bridge logged."""
    rig.command(b"T" + struct.pack("<H", width), 2)
    return [e for e in rig.events if e.kind == P.EV_TRIG][-1]


@pytest.mark.parametrize("range_um", [20_000, 1_234_567, 4_000_000])
def test_echo_width_to_the_cycle(range_um):
    rig = Rig()
    off = calibrate_icp(rig)
    s = P.StateRecords()
    s.range_um(rig.ranger, range_um)
    rig.state(s)
    t = trig(rig, 200)
    rig.run(rig.cycle + 80_000 + range_um // 5)
    caps = rig.stamps()
    rig.close()
    assert t.value >= 160
    (rise, r_tag), (fall, f_tag) = caps
    assert (r_tag & 1, f_tag & 1) == (1, 0)
    width = round(range_um / 1e4 * NS_PER_CM * 1e-9 * F)          # 58.3 us per cm at 16 MHz
    assert (fall - rise) % 65536 == width % 65536
    assert (rise - off - t.cycle) % 65536 == ECHO_DELAY


def test_no_echo_gives_the_timeout_pulse_and_a_dead_ranger_none():
    rig = Rig()
    s = P.StateRecords()
    s.range_um(rig.ranger, P.RANGE_TIMEOUT)
    rig.state(s)
    t = trig(rig, 200)
    rig.run(t.cycle + ECHO_DELAY + TIMEOUT + 1000)
    ins = [e for e in rig.events if e.kind == P.EV_IN and e.id == rig.icp and e.cycle > t.cycle]
    assert [e.value for e in ins] == [1, 0]
    assert ins[1].cycle - ins[0].cycle == TIMEOUT
    s = P.StateRecords()
    s.range_um(rig.ranger, P.RANGE_SILENT)
    rig.state(s)
    t2 = trig(rig, 200)
    rig.run(t2.cycle + ECHO_DELAY + TIMEOUT + 1000)
    assert not [e for e in rig.events if e.kind == P.EV_IN and e.id == rig.icp and e.cycle > t2.cycle]
    # a TRIG pulse shorter than 10 us is not a trigger
    s = P.StateRecords()
    s.range_um(rig.ranger, 500_000)
    rig.state(s)
    t3 = trig(rig, 40)
    rig.run(t3.cycle + 100_000)
    rig.close()
    assert t3.value < 160
    assert not [e for e in rig.events if e.kind == P.EV_IN and e.id == rig.icp and e.cycle > t3.cycle]


def test_twi_reads_byte_for_byte_and_writes_land_in_the_registers():
    rig = Rig()
    assert rig.command(b"I\x00\x04", 5) == b"\x00\xa0\xfb\x32\x0f"     # status 0, then the BNO055's ids
    rng = random.Random(55)
    sample = bytes(rng.randrange(256) for _ in range(24))
    later = bytes(rng.randrange(256) for _ in range(24))
    s = P.StateRecords()
    s.imu_sample(rig.cycle, 0x08, sample)                 # latched now
    s.imu_sample(rig.cycle + 10**9, 0x08, later)          # not before a minute of emulated time
    rig.state(s)
    assert rig.command(b"I\x08\x18", 25) == b"\x00" + sample
    assert rig.command(b"I\x14\x06", 7) == b"\x00" + sample[12:18]
    assert rig.command(b"w\x3d\x08", 1) == b"\x00"
    assert rig.command(b"I\x3d\x01", 2) == b"\x00\x08"
    writes = [(e.id, e.value) for e in rig.events if e.kind == P.EV_TWI_WRITE]
    reads = [e.id for e in rig.events if e.kind == P.EV_TWI_READ]
    s = P.StateRecords()
    s.imu_nak(True)
    rig.state(s)
    nak = rig.command(b"I\x08\x02", 3)
    rig.close()
    assert writes == [(0x3D, 0x08)]
    assert reads == [0x00, 0x08, 0x14, 0x3D]
    assert nak[0] != 0                                     # the firmware sees the NAK in TWSR


def test_ocr_writes_are_reported_with_their_cycle():
    rig = Rig()
    got = []
    for v in (0, 17, 128, 255, 64):
        stamp, back = struct.unpack("<HB", rig.command(b"P" + bytes((v,)), 3))
        assert back == v                                  # the timer's write handler, chained, stored it
        e = [e for e in rig.events if e.kind == P.EV_REG][-1]
        got.append((e.id, e.value, (stamp - (e.cycle - rig.sync)) % 65536))
        rig.run(rig.cycle + rng_gap(v))
    rig.close()
    assert [(i, v) for i, v, _ in got] == [(rig.ocr, v) for v in (0, 17, 128, 255, 64)]
    assert len({off for _, _, off in got}) == 1          # the write's cycle, at a fixed distance from TCNT1


def rng_gap(v):
    return 1000 + 37 * v


def test_adc_reads_the_millivolts_sent():
    """Each channel converts its own millivolts, as plant.pin_signals.adc_code says simavr 1.6 does
    (floor(mv * 1023 / 5000) against AVcc; the chip divides by 1024)."""
    rig = Rig()
    got = []
    for mv0, mv3 in ((2000, 3300), (259, 4999), (0, 5000), (1739, 1)):
        s = P.StateRecords()
        s.adc_mv(0, mv0)
        s.adc_mv(3, mv3)
        rig.state(s)
        got.append((struct.unpack("<H", rig.command(b"A\x00", 2))[0], struct.unpack("<H", rig.command(b"A\x03", 2))[0],
                    adc_code(mv0), adc_code(mv3)))
    rig.close()
    assert all(c0 == w0 and c3 == w3 for c0, c3, w0, w3 in got), got
    assert got[0][:2] == (409, 675)


def test_adc_above_channel_7_is_refused():
    rig = Rig()
    s = P.StateRecords()
    s.adc_mv(8, 1000)
    rig.state(s)
    with pytest.raises(BridgeDied, match="ADC0-7"):
        rig.run(rig.cycle + 100)
    rig.close()


def test_pull_up_is_not_re_raised_over_a_driven_pin():
    """simavr 1.6 re-raises an input's pull-up on every PORT/DDR write unless the pin is declared
    externally driven: B0 is driven low under an enabled pull-up while the firmware churns PORTB/DDRB."""
    rig = Rig()
    rig.edges([(rig.cycle + 100, rig.pcint, 0)])
    rig.run(rig.cycle + 1000)
    pinb = rig.command(b"W", 1)[0]
    changes = [e for e in rig.events if e.kind == P.EV_IN and e.id == rig.pcint]
    rig.close()
    assert pinb & 1 == 0
    assert [e.value for e in changes] == [1, 0]


def session_traffic():
    """A fixed script of edges, TRIG, TWI, OCR: every byte and event the bridge returned."""
    rig = Rig()
    rng = random.Random(99)
    e, t = toggles(rng, rig.cycle + 500, 80, rig.int2, 0, gap=(200, 900))
    rig.edges(e)
    s = P.StateRecords()
    s.range_um(rig.ranger, 777_000)
    s.imu_sample(rig.cycle + 3000, 0x08, bytes(range(18)))
    rig.state(s)
    out = [rig.run(t)[0].rx]
    out.append(rig.command(b"T\xc8\x00", 2))
    rig.run(rig.cycle + 80_000)
    out.append(rig.command(b"I\x08\x12", 19))
    out.append(rig.command(b"P\x42", 3))
    out.append(bytes(str(rig.stamps()), "ascii"))
    rig.close()
    return out, [(ev.cycle, ev.kind, ev.id, ev.value) for ev in rig.events]


def test_pin_traffic_is_deterministic():
    first, second = session_traffic(), session_traffic()
    assert first == second
    assert len(first[1]) > 85


def test_bad_pin_configuration_is_a_protocol_error():
    proc = subprocess.run([str(make_bridge()), str(PINS_FW)], input=b"G\x03\x00iZ9", capture_output=True, timeout=600)
    assert proc.returncode == 3
    assert b"bad pin input record" in proc.stderr
