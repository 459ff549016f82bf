"""Pins mode judged at the pins: the drivers' readings against what the rig drove, and a replay's pin outputs
against the recording's (one CheckItem each, as hil.check.checks)."""

from __future__ import annotations

from .checks import CheckItem, _le
from .tolerances import Tolerances


def pin_output_items(replayed, source) -> list[CheckItem]:
    """Pins mode under --firmware: the pin outputs the new build drove in the replay (OCR values, direction pins,
    ranger triggers: the bridge's /pins/out events) against the recording's: per output, the same values in the
    same order over the cycles both cover (the cycles themselves may move with the build's timing, which the
    timing checks judge; one event more or less at the end of the range is the cut)."""
    if not source.pin_events:
        return []
    if not replayed.pin_events:
        return [CheckItem("pins.outputs_vs_recording", "pins", False, None, 0.0,
                          "the recording has pin outputs and the replay none")]
    end = min(source.pin_events[-1][0], replayed.pin_events[-1][0])

    def channels(events):
        out: dict[tuple[int, int], list[int]] = {}
        for cycle, kind, pin, value in events:
            if cycle <= end:
                out.setdefault((kind, pin), []).append(value)
        return out

    a, b = channels(source.pin_events), channels(replayed.pin_events)
    n, first, total = 0, None, 0
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key, []), b.get(key, [])
        total += len(va)
        diff = [k for k, (x, y) in enumerate(zip(va, vb)) if x != y]
        n += len(diff) + max(0, abs(len(va) - len(vb)) - 1)
        if diff and first is None:
            first = (key, diff[0], va[diff[0]], vb[diff[0]])
    where = (f"; first: output kind {first[0][0]} id {first[0][1]}, event {first[1]}: recording {first[2]}, "
             f"this build {first[3]}") if first else ""
    return [CheckItem("pins.outputs_vs_recording", "pins", n == 0, float(n), 0.0,
                      f"pin output values differing from the recording's, output by output in order, over {total} "
                      f"events to cycle {end}{where}")]


def pin_reading_items(run, tol: Tolerances) -> list[CheckItem]:
    """Pins mode: what the board's drivers read (HIL_BOARD_SENSORS) against what the rig drove at the pins (the
    frame's values): each encoder count between the rig's counts at the frame's instant and at the next frame's
    (the board samples in between: the edges in flight), the IMU's heading and rate as served, the battery
    within one ADC LSB. The reference steps on the board's readings; this judges the drivers."""
    board = run.board or {}
    if not board:
        return []
    t = tol.data.get("pins", {})
    frames = run.frames
    idx = {int(f["time_us"]): i for i, f in enumerate(frames)}
    enc_bad, enc_worst, enc_first, n = 0, 0, None, 0
    imu = {"heading": [0, None], "gyro_z": [0, None]}
    batt, batt_at = 0.0, None
    for time_us, b in sorted(board.items()):
        i = idx.get(int(time_us))
        if i is None:
            continue
        f = frames[i]
        n += 1
        for key in imu:
            if int(b[key]) != int(f[key]):
                imu[key][0] += 1
                imu[key][1] = imu[key][1] if imu[key][1] is not None else time_us / 1e6
        d = abs(int(b["battery_mv"]) - int(f["battery_mv"]))
        if d > batt:
            batt, batt_at = float(d), time_us / 1e6
        if i + 1 < len(frames):
            for x, a, c in zip(b["enc"], f["enc"], frames[i + 1]["enc"]):
                out = max(min(a, c) - int(x), int(x) - max(a, c), 0)
                if out:
                    enc_bad += 1
                    enc_first = enc_first if enc_first is not None else time_us / 1e6
                enc_worst = max(enc_worst, out)
    items: list[CheckItem] = []
    _le(items, "pins.encoder_counts", "pins", enc_bad, t.get("encoder_outside", 0),
        f"wheel counts the driver read outside the rig's counts at the frame and the next ({n} readings; worst "
        f"{enc_worst} counts" + (f", first at {enc_first:.2f} s)" if enc_first is not None else ")"))
    for key, (bad, at) in imu.items():
        _le(items, f"pins.imu_{key}", "pins", bad, t.get("imu_mismatches", 0),
            f"readings whose {key} differs from the register the rig served" + (f" (first at {at:.2f} s)" if at else ""))
    _le(items, "pins.battery_mv", "pins", batt, t.get("battery_mv", 19.53),
        "largest |battery read - ADC input| mV (one LSB: 20,000 / 1,024 mV)" + (f" at {batt_at:.2f} s" if batt_at else ""))
    return items
