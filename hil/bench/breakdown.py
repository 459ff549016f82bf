"""Where a session's wall time goes: the firmware (bridge executing AVR, or the host build), the pipe, parsing...

Usage: .venv/bin/python -m hil.bench.breakdown [--target sim|host] [--io serial|pins] [--duration S]
       [--no-record] [--scenario S] [--controller C] [--codec fast|pymavlink] [--json]

Runs one session in this process, as ``hil run --target T --io IO --uncertainty 0.2 --variation const``
does (default: the rect AH2 run with recording, 60 s, on simavr; ``--io pins`` runs the robot profile's
board with its sensors and motors on pins), with a timer around each part (exclusive time: a part called
inside another counts only once), and reads the firmware process's own CPU time from /proc before it
quits. Prints wall seconds and shares, and the load average:

- firmware executing: the bridge process's user + sys CPU time (sim: simavr executing AVR code), or the
  host build's process (host);
- pipe wait and hand-off: wall time inside ``BridgeClient.run`` (sim) or the host pty's poll and write
  (host), less the firmware process's CPU time;
- packing and parsing: ``FrameEncoder._pack``/``_pack_hot`` and ``FrameDecoder.feed`` (the rig's decoder,
  the tap's and the twin's);
- pin signals (pins mode): ``PinRig`` building the period's pin events and reading the duties back;
- reference: the float64 twin (``LiveReference.feed`` without its parsing);
- plant: ``World`` (sensors, dynamics, truth) and, in pins mode, ``PinWorld`` around it;
- recording: the Recorder, the Foxglove channels and the truth's JSON (on whatever thread they run);
- loop and rest: the session's wall time less all of the above on the main thread.

``--codec pymavlink`` runs the session with pymavlink for every message (the codec before the
precompiled layouts of ``hil.fastcodec``), for a side-by-side figure in one run.

Parts run on the recording's writer thread (hil.record.worker) are listed as such: they overlap the
main thread's (mostly its waits for the firmware), so the shares no longer add up to 100 %.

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
PIPE = "pipe wait and hand-off"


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

    from hil.link.hostproc import HostProcessLink
    from hil.session import pins

    timer.wrap(BridgeClient, "run", PIPE)
    for name in ("poll", "_write"):
        timer.wrap(HostProcessLink, name, PIPE)
    timer.wrap(FrameDecoder, "feed", "packing and parsing: parse")
    for name in ("_pack", "_pack_hot"):
        timer.wrap(FrameEncoder, name, "packing and parsing: pack")
    for name in ("send_period", "send_state", "collect", "apply", "duty"):
        timer.wrap(pins.PinRig, name, "pin signals (pins mode)")
    for name in ("sensor_frame", "actuate", "_parts", "_ranges"):
        timer.wrap(pins.PinWorld, name, "plant")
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


def _firmware_pid(link) -> int | None:
    """The pid of the process running the firmware behind ``link`` (the bridge, or the host build)."""
    inner = link
    while inner is not None:
        client = getattr(inner, "_client", None)
        if client is not None:
            return client._proc.pid
        proc = getattr(inner, "process", None)
        if proc is not None and hasattr(proc, "pid"):
            return proc.pid
        inner = getattr(inner, "inner", None)
    return None


def session_config(ns, record: Path | None):
    """The SessionConfig the benchmark runs (what ``hil run`` would, for these options)."""
    from hil.session import SessionConfig

    kw = {"profile": "robot", "io": "pins"} if ns.io == "pins" else {"profile": "paper"}   # serial: the paper robot
    return SessionConfig(target=ns.target, scenario=ns.scenario, controller=ns.controller, uncertainty=0.2,
                         variation="const", duration_s=ns.duration, record=record, **kw)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", choices=("sim", "host"), default="sim", help="simavr (default) or the host build")
    parser.add_argument("--io", choices=("serial", "pins"), default="serial",
                        help="pins: the robot board's build with sensors and motors on pins (sim only, robot profile)")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument("--scenario", default="rect")
    parser.add_argument("--controller", default="ah2")
    parser.add_argument("--codec", choices=("fast", "pymavlink"), default="fast",
                        help="pymavlink: every message through pymavlink (the codec before hil.fastcodec)")
    parser.add_argument("--no-thread", action="store_true", help="recording on the loop's thread (as before)")
    parser.add_argument("--switch-interval", type=float, default=None, help="sys.setswitchinterval (s)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ns = parser.parse_args(argv)
    if ns.io == "pins" and ns.target != "sim":
        print("breakdown: --io pins runs only on --target sim (the robot board under simavr); drop --target host",
              file=sys.stderr)
        return 2
    from hil import protocol
    from hil.errors import HilError
    from hil.session import runner

    tmp = None
    record = None
    if not ns.no_record:
        import tempfile
        tmp = tempfile.TemporaryDirectory(prefix="breakdown-")
        record = Path(tmp.name) / "b.mcap"
    try:
        cfg = session_config(ns, record)
    except HilError as exc:
        print(f"breakdown: {exc}", file=sys.stderr)
        return 2
    timer = PartTimer()
    instrument(timer)
    fw_cpu = {}
    close = runner.Session._close
    hot_codec = protocol.hot_codec

    def close_reading_cpu(self):
        pid = _firmware_pid(self.link)
        if pid is not None:
            try:
                fw_cpu["s"] = cpu_seconds(pid)
            except OSError:
                pass
        return close(self)

    runner.Session._close = close_reading_cpu
    if ns.codec == "pymavlink":
        protocol.hot_codec = lambda fast: None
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
        protocol.hot_codec = hot_codec
        timer.restore()
        if tmp is not None:
            tmp.cleanup()
    if "s" not in fw_cpu:
        print("breakdown: the firmware process's CPU time could not be read; no breakdown", file=sys.stderr)
        return 1
    parts = dict(timer.totals)
    fw = fw_cpu["s"]
    pipe = parts.pop(PIPE, 0.0)
    what = "bridge executing AVR (bridge CPU)" if ns.target == "sim" else "host build executing (its CPU)"
    rows = [(what, fw), (PIPE, max(0.0, pipe - fw))]
    rows += sorted(parts.items(), key=lambda kv: -kv[1])
    main_thread = pipe + sum(v for k, v in parts.items() if not k.startswith("writer thread"))
    rows.append(("loop and rest (main thread)", max(0.0, wall - main_thread)))
    load = os.getloadavg()
    periods = len(session.steps)
    runs = timer.calls.get(PIPE, 0)
    if ns.json:
        import json
        print(json.dumps({"target": ns.target, "io": ns.io, "codec": ns.codec, "record": not ns.no_record,
                          "duration_s": cfg.duration_s, "wall_s": wall, "rtf": cfg.duration_s / wall,
                          "rig_cpu_s": rig_cpu, "firmware_cpu_s": fw, "load_average": list(load), "ok": result.ok,
                          "periods": periods, "link_calls": runs, "parts_s": dict(rows)}))
        return 0 if result.ok else 1
    print(f"session {cfg.duration_s:g} s simulated ({ns.target}, io {ns.io}, codec {ns.codec}, "
          f"{'no recording' if ns.no_record else 'recording'}), wall {wall:.2f} s (rtf {cfg.duration_s / wall:.2f} x), "
          f"rig CPU {rig_cpu:.2f} s, firmware CPU {fw:.2f} s, load average {' '.join(f'{x:.2f}' for x in load)}, "
          f"ok={result.ok}")
    link = "exchanges with the bridge" if ns.target == "sim" else "host pty polls and writes"
    print(f"  {link}: {runs} for {periods} control periods ({runs / max(1, periods):.3f} a period)")
    for name, secs in rows:
        print(f"  {name:<48} {secs:7.2f} s  {100 * secs / wall:5.1f} %")
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
