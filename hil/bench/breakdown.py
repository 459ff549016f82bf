"""Where a simavr session's wall time goes: the bridge executing AVR code, the pipe, parsing, the plant...

Usage: .venv/bin/python -m hil.bench.breakdown [--duration S] [--no-record] [--scenario S] [--controller C]

Runs one session in this process, as ``hil run --target sim --uncertainty 0.2 --variation const``
does (default: the rect AH2 run with recording, 60 s), with a
timer around each part (exclusive time: a part called inside another counts only once), and reads the
bridge process's own CPU time from /proc before it quits. Prints wall seconds and shares:

- bridge executing AVR: the bridge process's user + sys CPU time;
- pipe wait and hand-off: wall time inside ``BridgeClient.run`` less the bridge's CPU time;
- pymavlink parse / pack: ``FrameDecoder.feed`` / ``FrameEncoder._pack``;
- reference: the float64 twin (``LiveReference.feed`` without its parsing);
- plant: ``World`` (sensors, dynamics, truth);
- recording: the Recorder, the Foxglove channels and the truth's JSON (on whatever thread they run);
- loop and rest: the session's wall time less all of the above on the main thread.

Parts run on the recording's writer thread (hil.record.worker) are listed as such: they overlap the
main thread's (mostly its waits for the bridge), so the shares no longer add up to 100 %.

Timers add about a microsecond per call, so the figures are slightly pessimistic for the small parts.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

CLK_TCK = os.sysconf("SC_CLK_TCK")


class PartTimer:
    """Exclusive wall time per part: wraps methods, a part inside another is taken out of the outer one."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._local = threading.local()
        self._undo: list = []

    def wrap(self, owner, name: str, part: str) -> None:
        fn = owner.__dict__[name]
        totals, calls, local = self.totals, self.calls, self._local

        def timed(*args, **kwargs):
            stack = getattr(local, "stack", None)
            if stack is None:
                stack = local.stack = []
            stack.append(0.0)
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                took = time.perf_counter() - t0
                inner = stack.pop()
                where = part if threading.current_thread() is threading.main_thread() else "writer thread: " + part
                totals[where] += took - inner
                calls[where] += 1
                if stack:
                    stack[-1] += took

        setattr(owner, name, timed)
        self._undo.append((owner, name, fn))

    def restore(self) -> None:
        for owner, name, fn in reversed(self._undo):
            setattr(owner, name, fn)
        self._undo.clear()


def cpu_seconds(pid: int) -> float:
    """user + sys time of a live process."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def instrument(timer: PartTimer) -> None:
    """Put the timers in: each part of the session's work named as in the module docstring."""
    from plant.world import World
    from hil.link.bridge import BridgeClient
    from hil.protocol import FrameDecoder, FrameEncoder
    from hil.record import writer
    from hil.record.foxglove import FoxgloveScene
    from hil.session import loop, twin

    timer.wrap(BridgeClient, "run", "pipe wait and hand-off")
    timer.wrap(FrameDecoder, "feed", "pymavlink parse")
    timer.wrap(FrameEncoder, "_pack", "pymavlink pack")
    timer.wrap(twin.LiveReference, "feed", "reference (float64 twin)")
    for name in ("actuate", "sensor_frame", "ranges_due", "truth", "desired"):
        if name in World.__dict__:
            timer.wrap(World, name, "plant")
    for name in ("raw", "mavlink", "json", "write", "event", "flush", "close"):
        timer.wrap(writer.Recorder, name, "recording")
    for name in ("truth", "rx", "tx", "start"):
        timer.wrap(FoxgloveScene, name, "recording")
    if "jsonable" in loop.__dict__:
        timer.wrap(loop, "jsonable", "recording")
    for extra in _extra_parts():
        timer.wrap(*extra)


def _extra_parts():
    """Parts of modules that may not exist in every revision (the writer thread, the truth encoder)."""
    out = []
    try:
        from hil.record import truthjson
        out.append((truthjson, "truth_json", "recording"))
    except ImportError:
        pass
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument("--scenario", default="rect")
    parser.add_argument("--controller", default="ah2")
    parser.add_argument("--no-thread", action="store_true", help="recording on the loop's thread (as before)")
    parser.add_argument("--switch-interval", type=float, default=None, help="sys.setswitchinterval (s)")
    ns = parser.parse_args(argv)
    from hil.session import SessionConfig, runner

    tmp = None
    record = None
    if not ns.no_record:
        import tempfile
        tmp = tempfile.TemporaryDirectory(prefix="breakdown-")
        record = Path(tmp.name) / "b.mcap"
    cfg = SessionConfig(target="sim", scenario=ns.scenario, controller=ns.controller, uncertainty=0.2,
                        variation="const", duration_s=ns.duration, record=record, profile="paper")
    timer = PartTimer()
    instrument(timer)
    bridge_cpu = {}
    close = runner.Session._close

    def close_reading_cpu(self):
        client = getattr(getattr(self.link, "inner", None), "_client", None)
        inner = self.link
        while client is None and inner is not None:
            client = getattr(inner, "_client", None)
            inner = getattr(inner, "inner", None)
        if client is not None:
            bridge_cpu["s"] = cpu_seconds(client._proc.pid)
        return close(self)

    runner.Session._close = close_reading_cpu
    try:
        if ns.switch_interval:
            sys.setswitchinterval(ns.switch_interval)
        session = runner.Session(cfg, **({"record_thread": False} if ns.no_thread else {}))
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        result = session.run()
        wall = time.perf_counter() - t0
        rig_cpu = time.process_time() - cpu0
    finally:
        runner.Session._close = close
        timer.restore()
        if tmp is not None:
            tmp.cleanup()
    parts = dict(timer.totals)
    bridge = bridge_cpu.get("s", 0.0)
    pipe = parts.pop("pipe wait and hand-off", 0.0)
    rows = [("bridge executing AVR (bridge CPU)", bridge), ("pipe wait and hand-off", max(0.0, pipe - bridge))]
    rows += sorted(parts.items(), key=lambda kv: -kv[1])
    main_thread = pipe + sum(v for k, v in parts.items() if not k.startswith("writer thread"))
    rows.append(("loop and rest (main thread)", max(0.0, wall - main_thread)))
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"session {cfg.duration_s:g} s simulated, wall {wall:.2f} s (rtf {cfg.duration_s / wall:.2f} x), "
          f"rig CPU {rig_cpu:.2f} s, bridge CPU {bridge:.2f} s, load average {load}, ok={result.ok}")
    periods = len(session.steps)
    runs = timer.calls.get("pipe wait and hand-off", 0)
    print(f"  exchanges with the bridge: {runs} for {periods} control periods ({runs / max(1, periods):.3f} a period)")
    for name, secs in rows:
        print(f"  {name:<48} {secs:7.2f} s  {100 * secs / wall:5.1f} %")
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
