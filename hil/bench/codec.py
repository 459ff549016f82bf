"""The hot messages' codec, precompiled layouts against pymavlink, side by side in one process.

Usage: .venv/bin/python -m hil.bench.codec [--frames N] [--rounds R] [--json]

Packs N sensor frames (FrameEncoder.sensor_frame) and parses N HIL_ACTUATOR replies in one stream
(FrameDecoder.feed, one frame a call as the link delivers them), with ``fast=True`` and ``fast=False``
alternately for R rounds; prints the median microseconds per message of each, their ratio and the load
average. The bytes and messages are checked equal on the way (a mismatch exits 1), so a figure is only
printed for codecs that agree.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time


def _frames(n: int) -> list[dict]:
    return [{"time_us": 10_000 * i, "desired_pos": [0.001 * i, -0.5, 0.01], "desired_vel": [0.2, 0.0, 0.0],
             "desired_acc": [0.0, 0.0, 0.0], "enc": [i, -i, 3 * i, 7], "acc": [12, -40, 4096], "gyro_z": i % 300,
             "heading": -i % 30000, "battery_mv": 0} for i in range(n)]


def _replies(n: int) -> list[bytes]:
    from hil import dialect

    mod = dialect.load()
    mav = mod.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    for i in range(n):
        out.append(mod.MAVLink_hil_actuator_message(10_000 * i, [0.01 * i, -0.2, 0.3, 0.0], 9000 + i, i % 256,
                                                    0, 2).pack(mav))
        mav.seq = (mav.seq + 1) % 256
    return out


def _round(fast: bool, frames, replies):
    from hil.protocol import FrameDecoder, FrameEncoder

    enc, dec = FrameEncoder(fast=fast), FrameDecoder(fast=fast)
    t0 = time.perf_counter()
    packed = [enc.sensor_frame(f)[1] for f in frames]
    t1 = time.perf_counter()
    parsed = [m for r in replies for m in dec.feed(r)]
    t2 = time.perf_counter()
    return (t1 - t0) / len(frames) * 1e6, (t2 - t1) / len(replies) * 1e6, packed, parsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6000, help="messages packed and parsed a round (default 6000)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    ns = parser.parse_args(argv)
    if ns.frames < 1 or ns.rounds < 1:
        print("codec: --frames and --rounds must be at least 1", file=sys.stderr)
        return 2
    frames, replies = _frames(ns.frames), _replies(ns.frames)
    times = {True: ([], []), False: ([], [])}
    load0 = os.getloadavg()
    for _ in range(ns.rounds):
        results = {}
        for fast in (False, True):
            pack_us, parse_us, packed, parsed = _round(fast, frames, replies)
            times[fast][0].append(pack_us)
            times[fast][1].append(parse_us)
            results[fast] = (packed, [(m.get_type(), m.to_dict(), bytes(m.get_msgbuf())) for m in parsed])
        if results[True] != results[False]:
            print("codec: the precompiled layouts and pymavlink disagree; no figure", file=sys.stderr)
            return 1
    load1 = os.getloadavg()
    med = {k: (statistics.median(v[0]), statistics.median(v[1])) for k, v in times.items()}
    fig = {"frames": ns.frames, "rounds": ns.rounds, "load_average_before": list(load0),
           "load_average_after": list(load1),
           "pymavlink_us": {"pack": med[False][0], "parse": med[False][1]},
           "fast_us": {"pack": med[True][0], "parse": med[True][1]},
           "ratio": {"pack": med[False][0] / med[True][0], "parse": med[False][1] / med[True][1]}}
    if ns.json:
        print(json.dumps(fig))
        return 0
    print(f"hot codec, {ns.frames} messages x {ns.rounds} rounds, alternating; load average "
          f"{' '.join(f'{x:.2f}' for x in load0)} -> {' '.join(f'{x:.2f}' for x in load1)}")
    print(f"  {'':<34} {'pymavlink':>10} {'layouts':>10} {'ratio':>7}")
    for i, what in enumerate(("pack HIL_SENSOR_FRAME (us/msg)", "parse HIL_ACTUATOR (us/msg)")):
        print(f"  {what:<34} {med[False][i]:10.2f} {med[True][i]:10.2f} {med[False][i] / med[True][i]:6.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
