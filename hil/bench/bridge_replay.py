"""A recording's rig-to-firmware bytes fed into a bridge at their recorded emulated times: what the bridge
benchmarks and the bridge identity tests replay (a --target sim recording's /link/tx)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

from ..link.bridge import BridgeClient, RunReply

NS_PER_S = 1_000_000_000


def recorded_tx(path: Path, until_ns: int | None = None) -> list[tuple[int, bytes]]:
    """(link_ns, bytes) of every rig -> firmware write of a --target sim recording (before ``until_ns``)."""
    from ..record import open_recording

    return [(p.link_ns, p.data) for _, _, _, p in open_recording(path).iter_messages(["/link/tx"])
            if until_ns is None or p.link_ns < until_ns]


def replay_runs(bridge: BridgeClient, tx: list[tuple[int, bytes]], tail_cycles: int = 0) -> Iterator[RunReply]:
    """Run the bridge to each write's cycle and queue it there, yielding every run reply; then, with
    ``tail_cycles``, one more run that long past the last write (its reply complete)."""
    freq, cycle = bridge.hello.freq, 0
    for link_ns, data in tx:
        target = -(-link_ns * freq // NS_PER_S)
        if target > cycle:
            reply = bridge.run(target)
            cycle = reply.cycle
            yield reply
        bridge.queue_tx(data)
    if tail_cycles:
        yield bridge.run(cycle + tail_cycles)
