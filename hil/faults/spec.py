"""The fault mini-language: ``KIND[=VALUE][@START[..END]]``, parsed into FaultSpec records.

Pure parsing and validation; what a fault does lives in ``wire``, ``link`` and ``sensors``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from hil.errors import ConfigError


class FaultSpecError(ConfigError):
    """A --fault SPEC that does not parse or is out of range."""


# kind -> (value type, needs @START, help line). Value types:
#   prob: probability in [0, 1]; dur: a duration (500ms, 2s, 300us); ticks: an integer; none: no value
KINDS: dict[str, tuple[str, bool, str]] = {
    "corrupt":            ("prob", False, "rig->fw: per byte, flip one random bit (any byte of a frame)"),
    "corrupt-payload":    ("prob", False, "rig->fw: per byte, flip one bit, payload and CRC bytes only (each hit frame = one CRC error)"),
    "drop":               ("prob", False, "rig->fw: per frame, the frame never goes on the wire"),
    "dup":                ("prob", False, "rig->fw: per frame, the frame is sent twice"),
    "truncate":           ("prob", False, "rig->fw: per frame, cut the frame short at a random byte"),
    "garbage":            ("prob", False, "rig->fw: per frame, a burst of 1-40 random bytes goes before it"),
    "delay":              ("dur", False, "rig->fw: every frame reaches the firmware this much later"),
    "jitter":             ("dur", False, "rig->fw: extra delay uniform in [0, VALUE] per frame (order kept)"),
    "rx-corrupt":         ("prob", False, "fw->rig: per byte, flip one random bit (any byte)"),
    "rx-corrupt-payload": ("prob", False, "fw->rig: per byte, flip one bit, payload and CRC bytes only"),
    "rx-drop":            ("prob", False, "fw->rig: per frame, the frame is lost"),
    "rx-delay":           ("dur", False, "fw->rig: every frame reaches the rig this much later"),
    "rx-jitter":          ("dur", False, "fw->rig: extra delay uniform in [0, VALUE] per frame"),
    "stall":              ("dur", True, "both ways: no byte passes for VALUE from START (a cut cable)"),
    "reset":              ("none", True, "reset the MCU at START (simavr: link.reset(); host: restart the process)"),
    "imu-freeze":         ("dur", True, "sensor frame: acc, gyro_z and heading hold their value at START for VALUE"),
    "enc-glitch":         ("ticks", True, "sensor frame: front-left encoder off by VALUE ticks from START (one frame unless ..END)"),
    "us-noecho":          ("dur", True, "ranges: all six rangers report no echo (65535) for VALUE from START"),
    "us-drop":            ("prob", False, "ranges: per HIL_RANGES frame, the frame is not sent"),
}

_UNITS = {"us": 1e-6, "ms": 1e-3, "s": 1.0}
_SPEC_RE = re.compile(r"^(?P<kind>[a-z][a-z0-9-]*)(?:=(?P<value>[^@]+))?(?:@(?P<start>[^.]+(?:\.[0-9]+)?[a-z]*)"
                      r"(?:\.\.(?P<end>.+))?)?$")


@dataclass(frozen=True)
class FaultSpec:
    """One parsed fault: kind, its value (probability, seconds or ticks), active window in session seconds."""

    kind: str
    value: float
    start_s: float = 0.0
    end_s: float = math.inf
    text: str = ""

    def active(self, t_s: float) -> bool:
        """True while session time t_s lies in [start_s, end_s)."""
        return self.start_s <= t_s < self.end_s


def parse_duration(text: str, spec: str) -> float:
    """'500ms', '2s', '300us' or a bare number of seconds -> seconds."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:e[-+]?[0-9]+)?)\s*(us|ms|s)?\s*", text)
    if not m:
        raise FaultSpecError(f"fault spec '{spec}': '{text}' is not a duration",
                             "write e.g. 500ms, 2s or 300us")
    return float(m.group(1)) * _UNITS[m.group(2) or "s"]


def _number(text: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FaultSpecError(f"fault spec '{spec}': '{text}' is not a number", "write e.g. corrupt=1e-3") from None
    if not math.isfinite(value):
        raise FaultSpecError(f"fault spec '{spec}': '{text}' is not finite", "write e.g. corrupt=1e-3")
    return value


def parse_one(text: str) -> FaultSpec:
    """One spec string -> FaultSpec; FaultSpecError naming the problem and the fix."""
    spec = text.strip()
    m = _SPEC_RE.match(spec)
    if not m:
        raise FaultSpecError(f"fault spec '{spec}' does not parse",
                             "write KIND[=VALUE][@START[..END]], e.g. drop=0.01 or stall=500ms@10s ('--fault help' lists kinds)")
    kind = m.group("kind")
    if kind not in KINDS:
        raise FaultSpecError(f"unknown fault '{kind}' in '{spec}'", "'hil run --fault help' lists the fault kinds")
    vtype, needs_start, _ = KINDS[kind]
    raw, start_t, end_t = m.group("value"), m.group("start"), m.group("end")
    if vtype == "none":
        if raw is not None:
            raise FaultSpecError(f"fault '{kind}' takes no value ('{spec}')", f"write {kind}@5s")
        value = 1.0
    elif raw is None:
        raise FaultSpecError(f"fault '{kind}' needs a value ('{spec}')", f"write e.g. {_example(kind)}")
    elif vtype == "prob":
        value = _number(raw, spec)
        if not 0.0 <= value <= 1.0:
            raise FaultSpecError(f"fault spec '{spec}': probability {raw} is out of range", "give a value in [0, 1], e.g. 1e-3")
    elif vtype == "dur":
        value = parse_duration(raw, spec)
        if value <= 0 or value > 3600:
            raise FaultSpecError(f"fault spec '{spec}': duration {raw} is out of range", "give a positive duration up to 3600s")
    else:
        value = _number(raw, spec)
        if value != int(value) or abs(value) > 2**31 - 1:
            raise FaultSpecError(f"fault spec '{spec}': {raw} is not a whole number of ticks", "write e.g. enc-glitch=500@5s")
    if needs_start and start_t is None:
        raise FaultSpecError(f"fault '{kind}' needs a start time ('{spec}')", f"write e.g. {_example(kind)}")
    start = parse_duration(start_t, spec) if start_t is not None else 0.0
    if end_t is not None:
        end = parse_duration(end_t, spec)
        if end <= start:
            raise FaultSpecError(f"fault spec '{spec}': window end {end_t} is not after its start {start_t}",
                                 "write @START..END with END > START, e.g. @2s..8s")
    elif vtype == "dur" and needs_start:
        end = start + value
    elif kind == "enc-glitch":
        end = start      # one frame: the first at or after START (see sensors)
    elif kind == "reset":
        end = start
    else:
        end = math.inf
    return FaultSpec(kind, value, start, end, spec)


def _example(kind: str) -> str:
    vtype, needs_start, _ = KINDS[kind]
    value = {"prob": "=0.01", "dur": "=500ms", "ticks": "=500", "none": ""}[vtype]
    return f"{kind}{value}{'@5s' if needs_start else ''}"


def parse_specs(items) -> list[FaultSpec]:
    """All --fault values (each may hold several specs separated by commas)."""
    out = []
    for item in items or ():
        if not isinstance(item, str):
            raise FaultSpecError(f"fault spec {item!r} is not text", "pass strings such as 'drop=0.01'")
        if not item.replace(",", "").strip():
            raise FaultSpecError(f"--fault {item!r} names no fault", "give one such as --fault drop=0.01 "
                                 "('hil run --fault help' lists them), or leave --fault out")
        for part in item.split(","):
            if part.strip():
                out.append(parse_one(part))
    return out


def help_text() -> str:
    """The table 'hil run --fault help' prints."""
    width = max(len(_example(k)) for k in KINDS)
    lines = ["fault specs: KIND[=VALUE][@START[..END]]  (times in session seconds: 500ms, 2s, 300us;",
             "  rates and delays act from START (default: the first control step) to END (default: the end);",
             "  several per --fault separated by commas; all random choices seeded by --seed)", ""]
    for kind, (_, _, doc) in KINDS.items():
        lines.append(f"  {_example(kind):<{width}}  {doc}")
    return "\n".join(lines)
