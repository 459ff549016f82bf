"""``hil bench``: measure speed, cost and headroom; print a table or JSON, optionally beside a baseline."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..paths import FIRMWARE_ELF
from ..params import DEFAULT_BAUD


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object (keys as in the table)")
    p.add_argument("--baseline", type=Path, default=None, metavar="FILE",
                   help="a previous 'hil bench --json' output: show each figure beside it with the ratio")
    p.add_argument("--quick", action="store_true", help="shortened runs (seconds, for tests); figures are noisier")
    p.add_argument("--session-seconds", type=float, default=None,
                   help="simulated seconds of each simavr session (default 25; --quick 1)")
    p.add_argument("--firmware", type=Path, default=FIRMWARE_ELF, help="AVR ELF (default build/avr/mecanum_hil.elf)")
    p.add_argument("--baud", type=int, default=DEFAULT_BAUD, help=f"link baud rate (default {DEFAULT_BAUD}, params.toml BAUD)")
    p.add_argument("--rate", type=float, default=100.0,
                   help="control rate of the measured sessions, Hz (default 100; cycle and link figures are per "
                        "period at it, e.g. --rate 400 --baud 1000000 --firmware ELF-BUILT-FOR-1000000)")
    p.add_argument("--repeat", type=int, default=1, metavar="N",
                   help="run each wall-timed part N times and keep the best (default 1; 3 on a busy machine)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--pins", action="store_true",
                   help="also measure pin-level emulation (--io pins beside --io serial, field AH2 on the robot "
                        "profile, alternated): wall and bridge CPU per simulated second, edges, awake fraction")
    p.add_argument("--campaign", action="store_true",
                   help="also measure campaign throughput: the batched reference at N = 1, 100, 1000 and a campaign "
                        "on 1 and 2 workers (sim s per wall s; about a minute)")
    p.add_argument("--hot", type=int, default=0, metavar="N",
                   help="also show where the firmware's awake cycles go: the N functions and source lines that "
                        "take most (per-address cycle counts from the bridge, mapped with avr-addr2line)")


def run(args) -> int:
    from ..bench import BenchConfig, BenchError, compare, format_report, load_baseline, run_bench

    if args.session_seconds is not None and not args.session_seconds > 0:
        raise BenchError(f"--session-seconds {args.session_seconds} must be positive", "give simulated seconds, e.g. 25")
    if args.hot < 0:
        raise BenchError(f"--hot {args.hot} must be 0 or more", "give how many rows to show, e.g. --hot 20")
    if not args.rate > 0:
        raise BenchError(f"--rate {args.rate} must be positive", "give a control rate in Hz, e.g. --rate 400")
    if args.repeat < 1:
        raise BenchError(f"--repeat {args.repeat} must be at least 1", "give how many runs to keep the best of, e.g. 3")
    baseline = load_baseline(args.baseline) if args.baseline else None
    progress = None if args.quiet else (lambda text: print(f"hil bench: {text} ...", file=sys.stderr, flush=True))
    result = run_bench(BenchConfig(quick=args.quick, session_s=args.session_seconds, elf=args.firmware,
                                   baud=args.baud, rate_hz=args.rate, repeat=args.repeat, hot=args.hot, campaign=args.campaign, pins=args.pins,
                                   progress=progress))
    comparisons = compare(result.figures, baseline) if baseline is not None else None
    if args.json:
        out = result.to_json()
        if comparisons is not None:
            out["baseline"] = {"file": str(args.baseline),
                               "figures": {c.key: {"baseline": c.baseline, "ratio": c.ratio, "verdict": c.verdict}
                                           for c in comparisons}}
        json.dump(out, sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
    else:
        print(format_report(result.figures, result.float_ops, result.meta, comparisons, result.notes))
        if result.hot is not None:
            from ..bench.hotspots import format_hotspots

            print("\nWhere the awake cycles go (hil bench --hot)\n-------------------------------------------")
            print(format_hotspots(result.hot))
        if result.hot_busiest is not None:
            from ..bench.hotspots import format_hotspots

            print("\nThe busiest period alone (hil bench --hot)\n------------------------------------------")
            print(format_hotspots(result.hot_busiest))
    return 0
