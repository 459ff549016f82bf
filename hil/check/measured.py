"""Timing the rig measures itself, not the firmware's word: wire latency per step, awake cycles per period.

Pure functions over a recording's raw link bytes and the simavr bridge's counters:

- **wire latency** of a step: from the end of the sensor frame's last byte on the line into the MCU's
  UART (the rig's write cycle plus the line's byte times, 11 bits a byte as simavr counts them, bytes
  back to back) to the first byte of the HIL_ACTUATOR reply leaving the UART (the bridge stamps each
  transmitted byte with the cycle of its UDR write);
- **awake cycles** of a period (one HIL_SENSOR_FRAME write to the next): cycles elapsed less the cycles
  the bridge counted the CPU asleep (/link/bridge, recorded at each write), exact under emulation; each
  period has a kind: whether HIL_RANGES came in it and whether HIL_TELEMETRY went out in it.
"""

from __future__ import annotations

from bisect import bisect_left

from .. import dialect

NS_PER_S = 1_000_000_000
BRIDGE_TOPIC = "/link/bridge"


def cycles_per_byte(freq: int, baud: int) -> int:
    """AVR cycles of one UART byte on the line (11 bits, as the bridge's hello says)."""
    return (freq * 11 + baud // 2) // baud


def _ids() -> dict[str, int]:
    mod = dialect.load()
    return {name: getattr(mod, f"MAVLINK_MSG_ID_{name}")
            for name in ("HIL_SENSOR_FRAME", "HIL_ACTUATOR", "HIL_RANGES", "HIL_TELEMETRY")}


def scan_frames(data: bytes, mav):
    """(message, first byte index, end index) of every good MAVLink frame in ``data`` (CRC checked by
    pymavlink's decode; anything else is skipped a byte at a time)."""
    i, n = 0, len(data)
    while i < n:
        stx = data[i]
        if stx == 0xFD and i + 12 <= n:
            size = 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
        elif stx == 0xFE and i + 8 <= n:
            size = 8 + data[i + 1]
        else:
            i += 1
            continue
        if i + size > n:
            break
        try:
            msg = mav.decode(bytearray(data[i:i + size]))
        except Exception:        # pymavlink raises its own MAVError (and struct errors) on a bad frame
            msg = None
        if msg is None:
            i += 1
            continue
        yield msg, i, i + size
        i += size


def tx_line(tx_records, freq: int, baud: int) -> tuple[bytes, list[int], list[int]]:
    """The rig's bytes as one stream, the cycle each byte's stop bit ends on the line, and each byte's
    write cycle: a write at cycle w starts when the line is free, bytes back to back."""
    cpb = cycles_per_byte(freq, baud)
    data, ends, writes, free = bytearray(), [], [], 0
    for link_ns, chunk in tx_records:
        w = -(-int(link_ns) * freq // NS_PER_S)
        start = max(w, free)
        ends.extend(start + (k + 1) * cpb for k in range(len(chunk)))
        writes.extend([w] * len(chunk))
        free = start + len(chunk) * cpb
        data += chunk
    return bytes(data), ends, writes


def rx_stream(rx_records) -> tuple[bytes, list[int]] | None:
    """The firmware's bytes as one stream with each byte's bridge cycle stamp; None if any record lacks them."""
    data, cycles = bytearray(), []
    for rec in rx_records:
        if rec.cycles is None:
            return None
        data += rec.data
        cycles.extend(rec.cycles)
    return bytes(data), cycles


def measure(tx_records, rx_records, counters: dict[int, tuple[int, int]], freq: int, baud: int) -> dict:
    """Per step ``latency`` [{time_us, latency_cycles}] and per period ``periods`` [{time_us, awake_cycles,
    kind}] (see the module docstring); ``available`` False with ``why`` when the recording cannot give them."""
    rx = rx_stream(rx_records)
    if rx is None or not rx_records:
        return {"available": False, "why": "the firmware's bytes carry no bridge cycle stamps (not a simavr run)"}
    if not counters:
        return {"available": False, "why": f"the recording has no {BRIDGE_TOPIC} counters (recorded before the "
                                           "rig measured awake cycles: re-record it, e.g. make golden)"}
    ids = _ids()
    mav = dialect.codec()
    tx_data, ends, writes = tx_line(tx_records, freq, baud)
    frames, ranges_at = [], []          # (time_us, write cycle, end cycle of last byte)
    for msg, a, b in scan_frames(tx_data, mav):
        mid = msg.get_msgId()
        if mid == ids["HIL_SENSOR_FRAME"]:
            frames.append((int(msg.time_us), writes[a], ends[b - 1]))
        elif mid == ids["HIL_RANGES"]:
            ranges_at.append(writes[a])
    ranges_at.sort()
    rx_data, rx_cycles = rx
    replies, telem_at = [], []
    for msg, a, _ in scan_frames(rx_data, mav):
        mid = msg.get_msgId()
        if mid == ids["HIL_ACTUATOR"]:
            replies.append((int(msg.time_us), rx_cycles[a]))
        elif mid == ids["HIL_TELEMETRY"]:
            telem_at.append(rx_cycles[a])
    telem_at.sort()
    # latency: each reply against the latest write of its frame that ended before it
    ended: dict[int, list[int]] = {}
    for t, _, end in frames:
        ended.setdefault(t, []).append(end)
    latency, seen = [], set()
    for t, first in replies:
        if t in seen:
            continue
        before = [e for e in ended.get(t, ()) if e <= first]
        if before:
            seen.add(t)
            latency.append({"time_us": t, "latency_cycles": first - max(before)})
    # awake cycles per period, from the bridge's counters at each frame write
    periods, missing = [], 0
    starts = [(t, w) for t, w, _ in frames]
    for (t, w0), (_, w1) in zip(starts, starts[1:]):
        c0, c1 = counters.get(w0), counters.get(w1)
        if c0 is None or c1 is None or w1 <= w0:
            missing += 1
            continue
        awake = (c1[0] - c0[0]) - (c1[1] - c0[1])
        kind = ["frame"]
        if _any_in(ranges_at, w0, w1):
            kind.append("ranges")
        if _any_in(telem_at, w0, w1):
            kind.append("telemetry")
        periods.append({"time_us": t, "awake_cycles": int(awake), "kind": "+".join(kind)})
    return {"available": True, "latency": latency, "periods": periods, "periods_without_counters": missing,
            "cycles_per_byte": cycles_per_byte(freq, baud)}


def _any_in(sorted_cycles: list[int], lo: int, hi: int) -> bool:
    """Whether any of the (sorted) cycles lies in [lo, hi)."""
    i = bisect_left(sorted_cycles, lo)
    return i < len(sorted_cycles) and sorted_cycles[i] < hi
