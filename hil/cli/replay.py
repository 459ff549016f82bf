"""``hil replay``: re-feed a recording's rig->firmware bytes into simavr, the host build or the reference."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=Path, help="a recording made by 'hil run --record'")
    p.add_argument("--target", default="sim", choices=("sim", "host", "reference"),
                   help="back-end: sim (AVR ELF under simavr, at the recorded byte times), host (host build, "
                        "in order, waiting for each reply) or reference (float64 pipeline)")
    p.add_argument("--firmware", type=Path, default=None,
                   help="sim: the AVR ELF (default build/avr/mecanum_hil.elf); host: the host binary")
    p.add_argument("--out", type=Path, default=None, help="record the replay into this new MCAP file")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --out file once the replay has succeeded (never the source)")
    p.add_argument("--until", type=float, default=None, metavar="SECONDS",
                   help="replay only the frames up to SECONDS of frame time")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--expect-match", action="store_true",
                   help="sim/host: exit 1 unless every HIL_ACTUATOR reply is identical to the source's "
                        "(the match report is printed either way)")


def run(args) -> int:
    from ..record.output import check_output
    from ..replay import ReplayConfig, replay

    if args.out is not None:   # before any work: never the source (by inode), never an existing file unasked
        check_output(args.out, args.overwrite, inputs=[args.file, args.firmware], what="--out")
    cfg = ReplayConfig(source=args.file, target=args.target, out=args.out, overwrite=args.overwrite,
                       elf=args.firmware if args.target == "sim" else None,
                       host_binary=args.firmware if args.target == "host" else None, until_s=args.until)
    result = replay(cfg)
    if args.json:
        json.dump(dataclasses.asdict(result), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"replayed {result.tx_records} tx records ({result.tx_bytes} B, {result.frames_sent} sensor frames) "
              f"from {result.source} into {result.target}: {result.actuators} HIL_ACTUATOR, "
              f"{result.telemetry} HIL_TELEMETRY, {result.reference_steps} reference steps, "
              f"{result.rx_bytes} B back in {result.wall_s:.2f} s" + (f"; wrote {result.out}" if result.out else ""))
        if result.match:
            from ..replay.match import Match

            m = result.match
            print(Match(**{k: m[k] for k in m if k != "matched"}).sentence())
        for note in result.notes:
            print(f"note: {note}")
    if args.expect_match and result.match.get("matched") is not True:
        print("hil replay: the replay did not match the source (--expect-match)", file=sys.stderr)
        return 1
    return 0
