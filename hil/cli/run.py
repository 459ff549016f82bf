"""``hil run``: a HIL session against simavr, the host build or a board."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from ..params import ParamTable, parse_assignments
from .. import settings
from ..session import Session, SessionConfig
from ..summary import format_table, session_rows
from ..session import VerdictCriteria
from plant.robot_ideal import IDEAL_HELP
from ..errors import ConfigError

_DEFAULT = VerdictCriteria()


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} must be positive")
    return value


def add_session_arguments(p: argparse.ArgumentParser) -> None:
    """The options of a session-running command: the run settings of hil.settings (shared with `hil sim` and
    `hil campaign run`), then the session's own."""
    p.add_argument("--target", default="sim",
                   help="sim (AVR build under simavr), host (host build on a pty), or a port: /dev/ttyACM0, "
                        "/dev/pts/N, rfc2217://host:port, socket://host:port, labgrid:PLACE (a labgrid farm's "
                        "place, acquired for the session; see --coordinator) (default: sim)")
    settings.add_run_arguments(p)
    p.add_argument("--ideal", nargs="?", const="all", default=None, metavar="LIST", help=IDEAL_HELP)
    p.add_argument("--io", default="serial", choices=("serial", "pins"),
                   help="serial: the plant's sensors reach the firmware as MAVLink frames (and a real board's "
                        "way); pins: under simavr the robot board's drivers read them on their pins "
                        "(needs --target sim --profile robot; default firmware build/robot/mecanum_hil_robot.elf)")
    p.add_argument("--pin-fault", action="append", default=[], metavar="KIND[:N][@T]",
                   help="--io pins: a part failing at the pins from T s on: encoder_stuck:W (wheel W's B channel "
                        "holds), ranger_silent:J (ranger J never echoes), imu_nak (repeatable)")
    p.add_argument("--firmware", type=Path, default=None, help="AVR ELF for --target sim (default build/avr/mecanum_hil.elf)")
    p.add_argument("--host-binary", type=Path, default=None, help="host build for --target host")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--realtime", dest="realtime", action="store_true", default=None,
                      help="pace by the wall clock (default for boards; with --target sim, simavr's emulated "
                           "time is held to the wall clock: N s of session take N s)")
    mode.add_argument("--lockstep", dest="realtime", action="store_false",
                      help="advance the plant only when the command arrived (default for sim and host)")
    p.add_argument("--timeout", type=positive_float, default=5.0, help="longest wait for any reply, and longest run of unanswered sensor frames, s (default 5)")
    p.add_argument("--no-reset", action="store_true", help="boards: do not pulse DTR on open")
    p.add_argument("--no-float64-twin", action="store_true",
                   help="do not run the float64 reference pipeline on the frames sent (no /reference/step, "
                        "no fw-vs-float64 agreement figures)")
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="MAVLink 2 sign parameter and mode changes with this 32-byte key "
                        "(python -m hil.signing keygen FILE; the board must be built with it)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="inject a fault, seeded by --seed (repeatable; 'hil run --fault help' lists them), "
                        "e.g. corrupt=1e-3, drop=0.01, jitter=2ms, stall=500ms@10s, reset@5s")
    v = p.add_argument_group("verdict (the session passes only if every criterion holds; a faulted session "
                             "that is expected to degrade relaxes them here)")
    v.add_argument("--min-steps", type=int, default=_DEFAULT.min_steps, metavar="N",
                   help=f"fewest control steps (default {_DEFAULT.min_steps})")
    v.add_argument("--min-reply-fraction", type=float, default=_DEFAULT.min_reply_fraction, metavar="F",
                   help="fewest sensor frames answered by their own HIL_ACTUATOR, as a fraction "
                        f"(default {_DEFAULT.min_reply_fraction:g})")
    v.add_argument("--max-rms-error", type=float, default=_DEFAULT.max_rms_position_error_m, metavar="M",
                   help=f"largest RMS position error, m (default {_DEFAULT.max_rms_position_error_m:g})")
    v.add_argument("--max-position-error", type=float, default=_DEFAULT.max_position_error_m, metavar="M",
                   help=f"largest position error at any step, m (default {_DEFAULT.max_position_error_m:g})")
    v.add_argument("--max-deadline-miss-fraction", type=float, default=_DEFAULT.max_deadline_miss_fraction,
                   metavar="F", help="real time only: most steps whose reply came after the next control "
                                     f"instant, as a fraction (default {_DEFAULT.max_deadline_miss_fraction:g})")
    v.add_argument("--max-step-period-fraction", type=float, default=_DEFAULT.max_step_period_fraction,
                   metavar="F", help="AVR only: longest firmware step over the control period "
                                     f"(default {_DEFAULT.max_step_period_fraction:g})")
    v.add_argument("--max-status-fraction", action="append", default=[], metavar="BIT=F",
                   help="most steps the firmware may flag with a status bit, as a fraction (repeatable; bits: "
                        + ", ".join(f"{k} {'1-min-reply-fraction' if f is None else f'{f:g}'}"
                                    for k, f in _DEFAULT.max_status_fraction.items()) + ")")


def verdict_from_args(args) -> VerdictCriteria:
    """The verdict criteria of the command line's flags."""
    return VerdictCriteria(min_steps=args.min_steps, min_reply_fraction=args.min_reply_fraction,
                           max_rms_position_error_m=args.max_rms_error,
                           max_position_error_m=args.max_position_error,
                           max_deadline_miss_fraction=args.max_deadline_miss_fraction,
                           max_step_period_fraction=args.max_step_period_fraction,
                           max_status_fraction={**_DEFAULT.max_status_fraction,
                                                **status_limits(args.max_status_fraction)})


def status_limits(items: list) -> dict:
    """--max-status-fraction BIT=F, ... as {bit: fraction}; ConfigError (exit 2) on a malformed one."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"--max-status-fraction {item!r} is not BIT=F",
                              "write e.g. --max-status-fraction sensor_fault=0.9") from None
        if not sep:
            raise ConfigError(f"--max-status-fraction {item!r} is not BIT=F",
                              "write e.g. --max-status-fraction sensor_fault=0.9")
    return out


def config_from_args(args) -> SessionConfig:
    table = ParamTable.load()
    return SessionConfig(
        target=args.target, scenario=args.scenario, controller=args.controller, uncertainty=args.uncertainty,
        variation=args.variation, rate_hz=args.rate, baud=args.baud, duration_s=args.duration, seed=args.seed,
        record=getattr(args, "record", None), realtime=args.realtime, elf=args.firmware,
        host_binary=args.host_binary, params=parse_assignments(args.param, table), timeout_s=args.timeout, handshake_timeout_s=args.timeout,
        reset_on_open=not args.no_reset, faults=list(args.fault), signing_key=args.signing_key,
        float64_twin=not args.no_float64_twin, verdict=verdict_from_args(args),
        overwrite=getattr(args, "overwrite", False), profile=args.profile, robot_toml=args.robot_toml,
        io=getattr(args, "io", "serial"), pin_faults=list(getattr(args, "pin_fault", [])),
        ideal=getattr(args, "ideal", None) or "none")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_session_arguments(p)
    p.add_argument("--record", type=Path, default=None, metavar="FILE.mcap", help="record every exchange to MCAP")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --record file once the session has run to a verdict (exit 0 or 1); "
                        "a session that cannot run or is interrupted leaves it as it was and keeps its own "
                        "recording in NAME.partial.mcap")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--coordinator", default=None, metavar="HOST:PORT",
                   help="--target labgrid:PLACE: the labgrid coordinator (default $LG_COORDINATOR, else 127.0.0.1:20408)")
    p.add_argument("--live", type=port_number, nargs="?", const=8765, default=None, metavar="PORT",
                   help="serve the session live over the Foxglove WebSocket protocol on 127.0.0.1:PORT "
                        "(default 8765; 0 picks a free port): open it in Foxglove with 'Open connection'. "
                        "(Foxglove WebSocket protocol, subprotocol foxglove.websocket.v1 or foxglove.sdk.v1). "
                        "A slow viewer loses frames (counted per viewer in the summary; one that does not "
                        "read at all is disconnected), never slows the session")
    p.add_argument("--live-wait", type=positive_float, default=None, metavar="S",
                   help="with --live: hold the start until a viewer subscribes, at most S seconds "
                        "(a lockstep session may otherwise end before Foxglove connects)")
    p.add_argument("--live-host", default="127.0.0.1", metavar="ADDR",
                   help="interface for --live (default 127.0.0.1, this machine only; ::1 for IPv6, 0.0.0.0 for every "
                        "interface)")
    p.add_argument("--no-pin", action="store_true",
                   help="sim: let the rig and its bridge run on any core (default: both on one, where they "
                        "hand over to each other faster)")
    p.add_argument("--no-record-thread", action="store_true",
                   help="record on the control loop's own thread (default: a writer thread, off the loop)")
    p.add_argument("--mavlink-forward", default=None, metavar="udp:HOST:PORT",
                   help="mirror the firmware's MAVLink stream as UDP datagrams, for mavutil "
                        "(udpin:HOST:PORT) or MAVProxy (--master=udpin:HOST:PORT) to watch live")


def port_number(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) < 65536:
        raise argparse.ArgumentTypeError(f"'{text}' is not a port number (0..65535)")
    return int(text)


def watcher_rows(session) -> list[tuple[str, object, str]]:
    """Summary rows of the live view and the MAVLink mirror, when they ran."""
    rows = []
    if session.live is not None:
        live = session.live
        rows.append(("live view " + live.url, f"{live.sent} frames served, {live.dropped} dropped before "
                     f"the server, {len(live.viewer_stats)} viewer(s)", ""))
        for k, v in enumerate(live.viewer_stats, 1):
            rows.append((f"  viewer {k} ({v.peer})", f"{v.sent} frames sent, {v.dropped} dropped"
                         + (f", disconnected: {v.disconnected}" if v.disconnected else ""), ""))
    if session.forwarder is not None:
        fw = session.forwarder
        rows.append((f"mavlink forward udp:{fw.target.host}:{fw.target.port}",
                     f"{fw.datagrams} datagrams, {fw.bytes} B, {fw.dropped} dropped", ""))
    return rows


def watcher_figures(session) -> dict:
    """The same as JSON fields (for --json)."""
    out = {}
    if session.live is not None:
        out.update(live_url=session.live.url, live_frames_sent=session.live.sent,
                   live_frames_dropped=session.live.dropped,
                   live_viewers=[dataclasses.asdict(v) for v in session.live.viewer_stats])
    if session.forwarder is not None:
        out.update(mavlink_forward_datagrams=session.forwarder.datagrams,
                   mavlink_forward_dropped=session.forwarder.dropped)
    return out


def run(args) -> int:
    from ..progress import Progress

    if any(spec.strip() == "help" for spec in args.fault):
        from ..faults import help_text

        print(help_text())
        return 0
    cfg = config_from_args(args)
    live = None
    if args.live is not None:
        from ..live.server import LiveConfig

        live = LiveConfig(port=args.live, host=args.live_host, wait_for_viewer_s=args.live_wait or 0.0,
                          announce=lambda url: print(f"hil run: live view on {url} (Foxglove: Open connection)",
                                                     file=sys.stderr, flush=True))
    if args.mavlink_forward is not None:
        from ..live.forward import ForwardTarget

        ForwardTarget.parse(args.mavlink_forward)     # a bad address fails before anything starts
    from ..farm.hold import session_on_place, shut_link

    with session_on_place(cfg, args.coordinator, say=lambda text: print(f"hil run: {text}", file=sys.stderr)) as hold:
        progress = Progress(f"hil run {args.target}", enabled=not args.quiet)
        session = Session(cfg, progress=progress, live=live, mavlink_forward=args.mavlink_forward,
                          record_thread=not args.no_record_thread, pin_core=not args.no_pin)
        if hold is not None:                      # the exporter vanishing ends the session at once (exit 1)
            hold.watch(shut_link(session))
        try:
            result = session.run()
        finally:
            progress.close()
    flat = result.flat()
    if args.json:
        json.dump({**flat, **watcher_figures(session)}, sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
    else:
        print(format_table(session_rows(flat) + watcher_rows(session), title="HIL session summary"))
    if not result.ok:
        print(f"hil: {result.failure or 'session failed'}", file=sys.stderr)
        return 1
    return 0
