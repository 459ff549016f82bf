"""``hil check``: numerics, timing, resources and tracking of a recording or a fresh build, with exit codes for CI."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=Path, help="a recording (hil run --record, hil replay --out, a golden file)")
    p.add_argument("--firmware", type=Path, default=None,
                   help="replay the recording into this AVR ELF under simavr first, then check the new outputs")
    p.add_argument("--baseline", type=Path, default=None, help="a recording to compare against (recordings/golden/); with --firmware the default "
                        "is FILE itself (the same bytes into the recording's build give the same cycles)")
    p.add_argument("--tolerances", type=Path, default=None, help="tolerances file (default hil/tolerances.toml)")
    p.add_argument("--keep-replay", type=Path, default=None, help="with --firmware: keep the replay's MCAP here")
    p.add_argument("--until", type=float, default=None, metavar="SECONDS",
                   help="check only the first SECONDS of frame time (the baseline's too); faster replays")
    p.add_argument("--max-slowdown", type=float, default=None, metavar="PERCENT",
                   help="largest allowed growth of step and loop cycles (median, p99, max) against the baseline "
                        "(default: [timing] vs_baseline_pct of the tolerances, 2 %%)")
    p.add_argument("--allow-truncated", action="store_true",
                   help="check a truncated recording up to its last complete chunk (without it a truncated file fails)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--junit", type=Path, default=None, help="write JUnit XML (one testcase per check) to this file")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --junit or --keep-replay file (never an input; written beside it, renamed)")


def _write_junit(args, text: str) -> str | None:
    """Write the JUnit file whole or not at all (beside it, renamed); the one-line reason it could not be, or None."""
    from ..record.output import OutputError, write_output

    try:
        write_output(args.junit, text, overwrite=args.overwrite, what="--junit",
                     inputs=[p for p in (args.file, args.baseline, args.firmware, args.tolerances) if p is not None])
    except OutputError as exc:
        return f"hil: {exc}"
    except OSError as exc:
        return (f"hil: could not write the JUnit file {args.junit}: {exc.strerror or exc}; "
                "free space or pick another --junit path (an existing file there is unchanged)")
    return None


def run(args) -> int:
    from ..check import CheckConfig, CheckError, format_report, junit_xml, run_check

    try:
        rep = run_check(CheckConfig(file=args.file, firmware=args.firmware, baseline=args.baseline,
                                    tolerances=args.tolerances, keep_replay=args.keep_replay, overwrite=args.overwrite,
                                    until_s=args.until, max_slowdown_pct=args.max_slowdown,
                                    allow_truncated=args.allow_truncated))
    except CheckError as exc:
        if args.junit:
            failed = _write_junit(args, junit_xml(None, f"could not check: {exc}", str(args.file)))
            if failed:
                print(failed, file=sys.stderr)
        if args.json:
            json.dump({"exit_code": 2, "error": str(exc), "file": str(args.file)}, sys.stdout, indent=2)
            sys.stdout.write("\n")
        print(f"hil: could not check: {exc}", file=sys.stderr)
        return 2
    if args.junit:
        failed = _write_junit(args, junit_xml(rep))
        if failed:
            print(failed, file=sys.stderr)
            return 2
    if args.json:
        json.dump(rep.to_json(), sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
    else:
        print(format_report(rep))
    return rep.exit_code
