"""``hil export FILE --tlog OUT``: a recording's MAVLink traffic for MAVProxy, MAVExplorer and mavlogdump,
and the raw byte stream of each direction."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=Path, help="a recording made by 'hil run --record' or 'hil replay --out'")
    p.add_argument("--tlog", type=Path, default=None, metavar="OUT.tlog",
                   help="MAVProxy telemetry log of both directions (read it with: MAVLINK20=1 mavlogdump.py "
                        "--dialect mecanum_hil OUT.tlog, after 'hil dialect --install'); time stamps are the "
                        "session's UTC start plus link time")
    for direction, who in (("tx", "the rig sent the firmware"), ("rx", "the firmware sent the rig")):
        p.add_argument(f"--raw-{direction}", type=Path, default=None, metavar="OUT.bin",
                       help=f"every byte {who}, in order")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files (never the recording)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")


def run(args) -> int:
    from ..errors import ConfigError
    from ..record import open_recording
    from ..record.export import raw_stream, tlog_bytes
    from ..record.output import check_output, write_output

    outputs = [(args.tlog, "--tlog"), (args.raw_tx, "--raw-tx"), (args.raw_rx, "--raw-rx")]
    if not any(path for path, _ in outputs):
        raise ConfigError("say what to export", "give --tlog OUT.tlog and/or --raw-tx / --raw-rx OUT.bin")
    named = [p for p, _ in outputs if p is not None]
    if len({str(Path(p).resolve()) for p in named}) != len(named):
        raise ConfigError("two exports name the same file", "give each output its own name")
    for path, what in outputs:           # before any work: never the recording, never a file unasked
        if path is not None:
            check_output(path, args.overwrite, inputs=[args.file], what=what)
    rec = open_recording(args.file)
    report: dict = {"source": str(args.file)}
    if args.tlog is not None:
        data, counts = tlog_bytes(rec)
        write_output(args.tlog, data, overwrite=args.overwrite, inputs=[args.file], what="--tlog")
        report.update(tlog=str(args.tlog), tlog_bytes=len(data), **dataclasses.asdict(counts))
    for path, direction in ((args.raw_tx, "tx"), (args.raw_rx, "rx")):
        if path is not None:
            data = raw_stream(rec, direction)
            write_output(path, data, overwrite=args.overwrite, inputs=[args.file], what=f"--raw-{direction}")
            report[f"raw_{direction}"], report[f"raw_{direction}_bytes"] = str(path), len(data)
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    if args.tlog is not None:
        p, n = report["packets"], report["not_packets"]
        print(f"wrote {args.tlog}: {p['tx']} packets rig->firmware, {p['rx']} firmware->rig"
              + (f" ({n['tx'] + n['rx']} bytes that were no whole packet left out)" if n["tx"] + n["rx"] else "")
              + ("" if report["start_unix_us"] else "; the recording has no wall-clock start: time stamps "
                                                    "count from 1970"))
    for direction in ("tx", "rx"):
        if f"raw_{direction}" in report:
            print(f"wrote {report[f'raw_{direction}']}: {report[f'raw_{direction}_bytes']} bytes ({direction})")
    return 0
