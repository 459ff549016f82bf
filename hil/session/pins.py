"""`hil run --io pins`: the robot's parts on the firmware's pins under simavr (issue 20).

``PinRig`` declares the robot board's pins to the bridge from firmware/boards/robot/pinmap.toml and the
parts' state at the start pose, both at cycle 0 before the firmware runs (so its boot-time pings and IMU
set-up find real parts), then sends each period's encoder edges (with their cycles) and the state of the reactive parts (the range
each ranger will echo, the IMU registers latched at the period's start, the battery at the ADC pin),
and reads back what the firmware did (OCR and TCCR writes, IN1/IN2, TRIG pulses, TWI transfers).
Every request and every reply crosses the recorder (/pins/in, /pins/out) with its cycle, so
``hil replay`` feeds the same pin traffic at the same cycles.

``PinWorld`` wraps the plant for the control loop. Timing (stated, not hidden): at control instant
t_k the plant is advanced over [t_k, t_k+1) with the duties the PWM pins hold then, so the period's
encoder edges are known before the firmware runs through it; the duties the firmware writes during
period k drive the plant from t_k+1 (one period later than serial mode's zero-order hold from t_k).
"""

from __future__ import annotations

import math
import struct
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..link import pins as P
from ..paths import REPO_ROOT
from ..record.channels import ChannelSpec
from ..record.pins import PINS_IN, PINS_OUT, RECORD
from plant import pin_signals as S

PINMAP = REPO_ROOT / "firmware" / "boards" / "robot" / "pinmap.toml"

# ATmega2560 compare outputs: pin -> (OCRnx low byte, TCCRnA, its COMnx1 bit)
COMPARE_OUTPUTS = {
    "B7": (0x47, 0x44, 7), "G5": (0x48, 0x44, 5), "B4": (0xB3, 0xB0, 7), "H6": (0xB4, 0xB0, 5),
    "B5": (0x88, 0x80, 7), "B6": (0x8A, 0x80, 5), "E3": (0x98, 0x90, 7), "E4": (0x9A, 0x90, 5),
    "E5": (0x9C, 0x90, 3), "H3": (0xA8, 0xA0, 7), "H4": (0xAA, 0xA0, 5), "H5": (0xAC, 0xA0, 3),
    "L3": (0x128, 0x120, 7), "L4": (0x12A, 0x120, 5), "L5": (0x12C, 0x120, 3),
}
TRIG_MIN_S = 10e-6          # HC-SR04: TRIG high at least 10 us
ECHO_DELAY_S = 460e-6       # the module's 8-cycle 40 kHz burst and set-up before ECHO rises (CLASS, ~0.45 ms)


PIN_FAULT_KINDS = {"encoder_stuck": 4, "ranger_silent": 6, "imu_nak": 1}   # kind -> how many parts it may name


@dataclass(frozen=True)
class PinFault:
    """A part failing at the pins from time t_s on: encoder_stuck:W (wheel W's B channel holds its level),
    ranger_silent:J (ranger J never echoes), imu_nak (the IMU stops acknowledging its address)."""

    kind: str
    index: int
    t_s: float

    @classmethod
    def parse(cls, spec: str) -> "PinFault":
        """'KIND[:INDEX][@T]', e.g. 'encoder_stuck:2@1.5', 'imu_nak@3'."""
        head, _, at = spec.partition("@")
        kind, _, idx = head.partition(":")
        try:
            index = int(idx) if idx else 0
            t_s = float(at) if at else 0.0
        except ValueError:
            index, t_s = -1, 0.0
        n = PIN_FAULT_KINDS.get(kind)
        if n is None or not 0 <= index < n or not math.isfinite(t_s) or t_s < 0:
            raise ConfigError(f"bad --pin-fault '{spec}'",
                              "give encoder_stuck:W (W 0-3), ranger_silent:J (J 0-5) or imu_nak, optionally @T "
                              "(seconds of simulated time), e.g. encoder_stuck:1@2.0")
        return cls(kind, index, t_s)


@dataclass(frozen=True)
class PinMap:
    """firmware/boards/robot/pinmap.toml: the board's pins (wheel order FL, FR, RL, RR)."""

    enc_a: tuple[str, ...]
    enc_b: tuple[str, ...]
    trig: tuple[str, ...]
    echo: tuple[str, ...]
    pwm: tuple[str, ...]
    in1: tuple[str, ...]
    in2: tuple[str, ...]
    imu_address: int
    adc_channel: int
    divider: float

    @classmethod
    def load(cls, path: Path = PINMAP) -> "PinMap":
        try:
            t = tomllib.loads(Path(path).read_text())
            pm = cls(tuple(t["encoder"]["a"]), tuple(t["encoder"]["b"]), tuple(t["ranger"]["trig"]),
                     tuple(t["ranger"]["echo"]), tuple(t["motor"]["pwm"]), tuple(t["motor"]["in1"]),
                     tuple(t["motor"]["in2"]), int(t["imu"]["address"]), int(t["battery"]["adc_channel"]),
                     float(t["battery"]["divider"]))
        except (OSError, KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"cannot read the robot pin map {path}: {exc}", "see firmware/boards/robot/pinmap.toml") from None
        for pin in pm.pwm:
            if pin not in COMPARE_OUTPUTS:
                raise ConfigError(f"pin map: motor PWM pin {pin} is not a compare output", "use an OCnx pin (PINMAP.md)")
        if pm.adc_channel > 7:
            raise ConfigError(f"pin map: battery on ADC{pm.adc_channel}", "simavr 1.6 reads only ADC0-7")
        return pm


class PinRig:
    """The bridge's pins for the robot board: declaration, per-period inputs, decoded outputs."""

    def __init__(self, client, pinmap: PinMap, freq: int, ranger_us_per_cm: float, ranger_timeout_s: float,
                 recorder=None, cycles_to_ns=None, cycle: int = 0):
        self.client, self.map, self.freq = client, pinmap, int(freq)
        self.recorder = recorder
        self.cycles_to_ns = cycles_to_ns or (lambda c: c * 1_000_000_000 // self.freq)
        cfg = P.PinConfig()
        self.enc = [(cfg.driven_input(a, 0), cfg.driven_input(b, 0)) for a, b in zip(pinmap.enc_a, pinmap.enc_b)]
        lines = list(dict.fromkeys(pinmap.echo))
        line_id = {pin: cfg.driven_input(pin, 0) for pin in lines}
        self.rangers = [cfg.ranger(t, line_id[e]) for t, e in zip(pinmap.trig, pinmap.echo)]
        self.dir_ids = [(cfg.watched_output(a), cfg.watched_output(b)) for a, b in zip(pinmap.in1, pinmap.in2)]
        self.ocr_ids, self.tccr_ids, tccr = [], [], {}
        for pin in pinmap.pwm:
            ocr, tccra, _ = COMPARE_OUTPUTS[pin]
            self.ocr_ids.append(cfg.watched_register(ocr))
            if tccra not in tccr:
                tccr[tccra] = cfg.watched_register(tccra)
            self.tccr_ids.append(tccr[tccra])
        cfg.ranger_timing(round(ECHO_DELAY_S * freq), round(ranger_timeout_s * freq), round(TRIG_MIN_S * freq),
                          round(ranger_us_per_cm * 1000))
        cfg.twi_slave(pinmap.imu_address)
        self._record(PINS_IN, b"G" + struct.pack("<H", len(cfg.records)) + bytes(cfg.records), cycle)
        P.configure(client, cfg)
        self.counts = [0, 0, 0, 0]
        self.levels = [0] * 8          # IN1/IN2 of each wheel, as watched
        self.ocr = [0, 0, 0, 0]
        self.tccr = {i: 0 for i in set(self.tccr_ids)}
        self.trig_pulses = 0
        self.twi_reads = 0
        self.events_in = 0
        self.imu_nak = False

    # -- inputs ------------------------------------------------------------
    def send_period(self, cycle: int, c0: int, cycles: int, counts: list[int], psi0, psi1, k: float,
                    imu_regs: bytes, ranges_um: list[int | None], battery_pin_mv: int,
                    stuck: frozenset = frozenset(), imu_nak: bool = False) -> None:
        """Queue the period's inputs at bridge cycle ``cycle``: edges in [c0, c0 + cycles), the IMU
        registers latched at c0, the ranges the rangers will echo (None: the no-echo pulse; RANGE_SILENT:
        none at all), the battery's pin voltage. ``stuck``: wheels whose B channel holds its level."""
        edges = []
        for w in range(4):
            for c, ch, level in S.period_edges(self.counts[w], counts[w], psi0[w], psi1[w], k, c0, cycles):
                if ch == 1 and w in stuck:
                    continue
                edges.append((c, self.enc[w][ch], level))
        self.counts = list(counts)
        self.events_in += len(edges)
        data = P.encode_edges(edges) + self._state(c0, imu_regs, ranges_um, battery_pin_mv, imu_nak)
        self._record(PINS_IN, data, cycle)
        self.client.request(data, flush=False)

    def send_state(self, cycle: int, imu_regs: bytes, ranges_um: list[int | None], battery_pin_mv: int) -> None:
        """The reactive parts' state alone (no edges), e.g. at power-on: what the firmware's first pings,
        IMU reads and conversions find before the first period's inputs."""
        data = P.encode_edges([]) + self._state(cycle, imu_regs, ranges_um, battery_pin_mv, self.imu_nak)
        self._record(PINS_IN, data, cycle)
        self.client.request(data, flush=False)

    def _state(self, c0: int, imu_regs: bytes, ranges_um, battery_pin_mv: int, imu_nak: bool) -> bytes:
        st = P.StateRecords()
        for j, r in zip(self.rangers, ranges_um):
            st.range_um(j, P.RANGE_TIMEOUT if r is None else r)
        st.imu_sample(c0, S.IMU_DATA_REG, imu_regs)
        st.adc_mv(self.map.adc_channel, battery_pin_mv)
        if imu_nak != self.imu_nak:                    # sent when it changes
            st.imu_nak(imu_nak)
            self.imu_nak = imu_nak
        return st.encode()

    # -- outputs -----------------------------------------------------------
    def collect(self, cycle: int) -> list[P.PinEvent]:
        """What the firmware did on its pins since the last collect (recorded on /pins/out)."""
        head = self.client.request(b"O", 5)
        (n,) = struct.unpack_from("<I", head, 1)
        body = self.client.read_more(n * P.EVENT.size)
        self._record(PINS_OUT, body, cycle)
        events = [P.PinEvent(*P.EVENT.unpack_from(body, i * P.EVENT.size)) for i in range(n)]
        self.apply(events)
        return events

    def apply(self, events) -> None:
        """Track the output state (IN1/IN2 levels, OCR and TCCR values) through the events."""
        ocr_of = {rid: w for w, rid in enumerate(self.ocr_ids)}
        for e in events:
            if e.kind == P.EV_OUT:
                self.levels[e.id] = e.value & 1
            elif e.kind == P.EV_REG:
                if e.id in ocr_of:
                    self.ocr[ocr_of[e.id]] = e.value & 0xFF
                if e.id in self.tccr:
                    self.tccr[e.id] = e.value & 0xFF
            elif e.kind == P.EV_TRIG:
                self.trig_pulses += 1
            elif e.kind == P.EV_TWI_READ:
                self.twi_reads += 1

    def duty(self) -> list[int]:
        """Signed duty counts (-255..255) the pins give now: OCR while the compare output is connected,
        the sign from IN1/IN2 (IN1 high: forward; both low or both high: no drive)."""
        out = []
        for w, pin in enumerate(self.map.pwm):
            _, _, com = COMPARE_OUTPUTS[pin]
            on = (self.tccr[self.tccr_ids[w]] >> com) & 1
            mag = self.ocr[w] if on else 0
            in1, in2 = self.levels[self.dir_ids[w][0]], self.levels[self.dir_ids[w][1]]
            out.append(mag if in1 and not in2 else -mag if in2 and not in1 else 0)
        return out

    def _record(self, spec: ChannelSpec, data: bytes, cycle: int) -> None:
        if self.recorder is not None:
            self.recorder.write(spec, RECORD.pack(cycle) + data, self.cycles_to_ns(cycle))


class PinWorld:
    """The plant as the control loop sees it in pins mode (see the module docstring for the timing)."""

    def __init__(self, world, rig: PinRig, link, faults: tuple = ()):
        if world._robot is None:
            raise ConfigError("--io pins needs the robot profile (motors with PWM duties)", "add --profile robot")
        self.world, self.rig, self.link = world, rig, link
        self.faults = tuple(faults)
        self.held_duty = [0, 0, 0, 0]
        self.held_torque = [0.0, 0.0, 0.0, 0.0]
        self.duty_mismatch = 0          # periods where the pins' duties differ from HIL_ACTUATOR's
        c = world.constants
        self._acc_g, self._gyro_dps, self._no_echo = c.ACC_LSB_PER_G, c.GYRO_LSB_PER_DPS, c.RANGE_NO_ECHO
        self._k_rad = world.cpr / (2.0 * math.pi)
        self._period_cycles = int(round(world.dt * link.freq))

    def __getattr__(self, name):
        return getattr(self.world, name)

    def metrics(self) -> dict:
        """The plant's figures plus the pin traffic's."""
        r = self.rig
        link = self.link
        awake = 1.0 - link.sleep_cycles / link.cycle if link.cycle else None
        return {**self.world.metrics(), "io": "pins", "pin_edges_in": r.events_in, "trig_pulses": r.trig_pulses,
                "imu_reads": r.twi_reads, "duty_mismatch_periods": self.duty_mismatch, "awake_fraction": awake}

    def ranges_due(self):
        """No HIL_RANGES in pins mode: the firmware fires its rangers and times their echoes itself."""
        return None

    def power_on(self) -> None:
        """Before the firmware runs a cycle: the parts' state at the start pose (ranges, IMU, battery), so
        its boot-time pings, IMU set-up and first reads find the robot as it stands."""
        frame, regs, ranges, pin_mv = self._parts(self.world, self.world._robot)
        self.rig.send_state(self.link.cycle, regs, ranges, pin_mv)

    def _parts(self, w, side):
        """The parts' models now: (frame, BNO055 registers, ranges to echo, battery pin mV)."""
        frame = dict(w.sensor_frame())
        regs = S.bno055_registers(frame["acc"], frame["gyro_z"], frame["heading"], self._acc_g, self._gyro_dps)
        return frame, regs, self._ranges(side, w), S.battery_pin_mv(frame["battery_mv"], self.rig.map.divider)

    def sensor_frame(self) -> dict:
        w, side, rig, link = self.world, self.world._robot, self.rig, self.link
        frame, regs, ranges, pin_mv = self._parts(w, side)     # the parts' models at t_k
        psi0 = list(side.plant.psi)
        c0 = link.cycle                                 # the control instant t_k, as the bridge reached it
        t = w.time_s
        w.actuate(self.held_torque, self.held_duty)     # the plant through [t_k, t_k+1) with the pins' duties
        nxt = w.sensor_frame()
        on = [f for f in self.faults if f.t_s <= t]
        for f in on:
            if f.kind == "ranger_silent":
                ranges[f.index] = P.RANGE_SILENT
        faulty = {}                                     # keywords only while a --pin-fault acts
        if on:
            faulty = dict(stuck=frozenset(f.index for f in on if f.kind == "encoder_stuck"),
                          imu_nak=any(f.kind == "imu_nak" for f in on))
        rig.send_period(c0, c0, self._period_cycles, list(nxt["enc"]), psi0, list(side.plant.psi), self._k_rad,
                        regs, ranges, pin_mv, **faulty)
        # what the board will read on its pins, so the float64 twin mirrors the firmware's inputs
        frame["gyro_z"], frame["heading"] = S.registers_to_link(regs)
        frame["battery_mv"] = S.board_battery_mv(S.adc_code(pin_mv), int(self.rig.map.divider))
        return frame

    def actuate(self, torque4, duty4) -> None:
        """The duties read back from the pins drive the plant from the next control instant."""
        self.rig.collect(self.link.cycle)
        pins = self.rig.duty()
        if list(pins) != [int(d) for d in duty4]:
            self.duty_mismatch += 1
        self.held_duty, self.held_torque = pins, [float(t) for t in torque4]

    def _ranges(self, side, w) -> list[int | None]:
        """The range each ranger will echo if fired during this period (its reading at this pose)."""
        if w.scenario.arena is None:
            return [None] * len(self.rig.rangers)
        pose = side.plant.body[:3]
        out = []
        for j in range(len(self.rig.rangers)):
            mm, _ = side.rangers._reading(side.rangers.true_distance(j, pose, w.scenario.arena))
            out.append(S.range_um(mm, self._no_echo))
        return out


def open_pin_world(world, link, recorder=None, pinmap: Path = PINMAP, faults=()) -> PinWorld:
    """Declare the robot board's pins on a SimavrLink's bridge and wrap ``world`` for the loop."""
    prof = world._robot.prof if world._robot is not None else None
    if prof is None:
        raise ConfigError("--io pins needs the robot profile (motors with PWM duties)", "add --profile robot")
    rig = PinRig(link._client, PinMap.load(pinmap), link.freq, prof.ranger.us_per_cm, prof.ranger.timeout_s,
                 recorder=recorder, cycles_to_ns=link.cycles_to_ns, cycle=link.cycle)
    pins = PinWorld(world, rig, link, tuple(PinFault.parse(f) for f in faults))
    pins.power_on()
    return pins

