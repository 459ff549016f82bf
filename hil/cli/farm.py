"""``hil farm up --virtual N``: a labgrid farm of N virtual Megas on this machine, until Ctrl-C or SIGTERM."""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from ..errors import ConfigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="farm_command", metavar="ACTION", parser_class=type(p))
    up = sub.add_parser("up", help="labgrid's coordinator and exporters with virtual Megas, on loopback",
                        description="Start labgrid-coordinator, N virtual Arduino Megas (hil board virtual) and a "
                                    "labgrid-exporter for each (its serial port served by ser2net as a "
                                    "NetworkSerialPort), create a place per board matching it, print the coordinator "
                                    "address and the place names, and run until Ctrl-C or SIGTERM, which stop "
                                    "everything. Then: hil run --target labgrid:PLACE --coordinator ADDRESS.")
    up.add_argument("--virtual", type=int, required=True, metavar="N", help="how many virtual Megas (places)")
    up.add_argument("--port", type=int, default=20408,
                    help="the coordinator's port on 127.0.0.1 (default 20408, labgrid's; 0: any free port)")
    up.add_argument("--load", type=Path, default=None, metavar="HEX",
                    help="program every board's flash with this HEX first (default: boards keep their image; "
                         "a new farm's boards are erased: flash them with hil flash --port labgrid:PLACE)")
    up.add_argument("--free-run", action="store_true", help="boards: emulated time as fast as it goes")
    up.add_argument("--prefix", default="mega", help="place names PREFIX-0, PREFIX-1, ... (default mega)")
    up.add_argument("--state-dir", type=Path, default=None, metavar="DIR",
                    help="the coordinator's places, the logs and the flash images (default: a temporary folder, "
                         "removed when the farm stops)")
    up.add_argument("--json", action="store_true", help="print the coordinator and places as one JSON line")


class _Stop(Exception):
    """SIGTERM: stop the farm as Ctrl-C does."""


def _on_sigterm(signum, frame):
    raise _Stop()


def run(args) -> int:
    if getattr(args, "farm_command", None) != "up":
        raise ConfigError("say what to do with the farm", "use 'hil farm up --virtual N' (see 'hil farm up --help')")
    from ..farm.up import Farm, FarmConfig

    cfg = FarmConfig(boards=args.virtual, port=args.port, load=args.load, free_run=args.free_run,
                     prefix=args.prefix, state_dir=args.state_dir)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    signal.signal(signal.SIGINT, signal.default_int_handler)   # Ctrl-C, even where a shell started us ignoring it
    farm = Farm(cfg)
    try:
        farm.start()
        if args.json:
            print(json.dumps({"coordinator": farm.address, "places": farm.places, "state_dir": str(farm.state)}))
        else:
            print(f"labgrid coordinator {farm.address}")
            print(f"places {' '.join(farm.places)}")
            print(f"  try: LG_COORDINATOR={farm.address} hil run --target labgrid:{farm.places[0]}")
            print(f"       hil flash --port labgrid:{farm.places[0]} --coordinator {farm.address}")
            print("  Ctrl-C stops the farm")
        sys.stdout.flush()
        signal.pause()
        return 0
    except (_Stop, KeyboardInterrupt):
        return 0
    finally:
        started = bool(farm.procs)
        farm.stop()
        signal.signal(signal.SIGTERM, previous)
        if started:
            print("hil farm: stopped", file=sys.stderr)
