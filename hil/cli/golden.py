"""``hil golden``: regenerate the golden recordings (short rect and field runs, H2 and AH2, one field
AH2 run of the robot profile, and a short one of the robot board in pins mode) under simavr.

Each is a normal ``hil run`` recording, rewritten compactly (large zstd chunks)
with an extra ``hil.golden`` metadata record: the firmware's flash and static
SRAM (avr-size), so a check against it needs no ELF of the old build.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

GOLDEN_METADATA_NAME = "hil.golden"
MAX_BYTES = 2 * 1024 * 1024


@dataclass(frozen=True)
class GoldenRun:
    """One golden recording: scenario, controller, simulated seconds, plant profile, io (pins: the robot
    board's build, its sensors and motors on pins); every run must pass the session's default verdict."""

    scenario: str
    controller: str
    duration_s: float
    profile: str = "paper"
    io: str = "serial"
    tag: str = ""                                   # a named variant: its faults and params below
    faults: tuple[str, ...] = ()
    params: tuple[tuple[str, float], ...] = ()

    @property
    def name(self) -> str:
        suffix = ("" if self.profile == "paper" else f"-{self.profile}") + ("" if self.io == "serial" else f"-{self.io}")
        return f"{self.scenario}-{self.controller}{suffix}{f'-{self.tag}' if self.tag else ''}.mcap"


GOLDEN_RUNS = (GoldenRun("rect", "h2", 20.0), GoldenRun("rect", "ah2", 20.0),
               GoldenRun("field", "h2", 20.0), GoldenRun("field", "ah2", 20.0),
               # the robot profile's busiest step (stage 6 and the guard near the field's walls): its
               # step is judged against the 100 Hz budget on every build (tests/hil/check/test_golden_check.py)
               GoldenRun("field", "ah2", 20.0, profile="robot"),
               # the robot board in pins mode (its drivers, HIL_BOARD_SENSORS, /pins/in and /pins/out):
               # 7 s keeps the pin traffic under MAX_BYTES (10 s: 2.5 MB)
               GoldenRun("field", "ah2", 7.0, profile="robot", io="pins"),
               # branches no other golden exercises (hil check's coverage): a cut-cable stall (link loss, the
               # estimator's re-baseline, a skipped adaptation), HIL_RANGES withheld (the guard's stale ranges),
               # a tight m_p bound (the projection clips), a 2 mm wall gate (readings rejected), to the wall (13 s)
               GoldenRun("field", "ah2", 13.0, profile="robot", tag="branches",
                         faults=("stall=100ms@2s", "us-drop=1@3s..3.6s"),
                         params=(("WALL_GATE", 0.002), ("LAM_MAX_1", 3.15), ("TAU_MAX", 0.9))))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("recordings/golden"),
                   help="folder for the golden files (each replaced only once its new version is complete)")
    p.add_argument("--firmware", type=Path, default=None, help="AVR ELF (default build/avr/mecanum_hil.elf)")
    p.add_argument("--robot-firmware", type=Path, default=None,
                   help="the robot board's ELF for the pins-mode runs (default build/robot/mecanum_hil_robot.elf)")
    p.add_argument("--only", default=None, help="regenerate only files whose name contains this, e.g. rect-ah2")
    p.add_argument("--duration", type=float, default=None, help="override the simulated seconds of every run")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")


def compact_copy(src: Path, dst: Path, extra_metadata: dict[str, dict[str, str]],
                 chunk_size: int = 8 * 1024 * 1024, overwrite: bool = True, inputs=(), drop_topics=()) -> int:
    """Rewrite a complete recording with large zstd chunks plus extra metadata records, without the
    channels in ``drop_topics``; returns dst's size.

    dst is written beside itself and renamed at the end (hil.record.output): a failure leaves the
    old golden file as it was; dst is never src or one of ``inputs`` (device and inode)."""
    from mcap.writer import CompressionType, Writer

    from ..record import open_recording
    from ..record.output import OutputFile
    from ..record.writer import LIBRARY, PROFILE

    rec = open_recording(src)
    with OutputFile(dst, overwrite=overwrite, inputs=[src, *inputs], what="golden file") as f:
        w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True)
        w.start(PROFILE, LIBRARY)
        for name, data in rec.metadata_records:
            w.add_metadata(name, data)
        for name, data in extra_metadata.items():
            w.add_metadata(name, data)
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for ch, msg in rec.iter_raw():
            if ch.topic in drop_topics:
                continue
            if ch.id not in channel_ids:
                sid = 0
                if ch.schema_id:
                    if ch.schema_id not in schema_ids:
                        schema_ids[ch.schema_id] = w.register_schema(ch.schema_name, ch.schema_encoding,
                                                                     ch.schema_data)
                    sid = schema_ids[ch.schema_id]
                channel_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, sid, ch.metadata)
            w.add_message(channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()
    return dst.stat().st_size


def make_golden(run: GoldenRun, out_dir: Path, elf: Path) -> dict:
    """Record one golden run under simavr and write it compactly to out_dir/run.name."""
    from ..check import elf_sizes
    from ..session import Session, SessionConfig, portable_path

    out_dir.mkdir(parents=True, exist_ok=True)
    final = out_dir / run.name
    tmp = out_dir / f"{Path(run.name).stem}.session.mcap"   # the session's own file, rewritten compactly
    cfg = SessionConfig(target="sim", scenario=run.scenario, controller=run.controller,
                        duration_s=run.duration_s, record=tmp, elf=elf, overwrite=True, profile=run.profile,
                        io=run.io, faults=list(run.faults), params=dict(run.params))
    try:
        result = Session(cfg).run()
        if not result.ok:                 # a golden file is a passing session, or nothing
            from ..errors import SessionFailed

            raise SessionFailed(f"the golden session {run.name} failed its verdict: {result.failure}",
                                "fix the firmware or the run; the existing golden file is unchanged")
        sizes = elf_sizes(elf)
        meta = {"flash_bytes": str(sizes["flash_bytes"]), "sram_static_bytes": str(sizes["sram_static_bytes"]),
                "firmware_file": portable_path(elf), "command": "hil golden --out " + portable_path(out_dir),
                "scenario": run.scenario, "controller": run.controller, "duration_s": f"{run.duration_s:g}",
                "profile": run.profile, "io": run.io}
        from ..record.foxglove import TOPICS as FOXGLOVE_TOPICS

        # a golden file is a test case for check and replay: the Foxglove views (derived from the
        # same session, for people) are left out, which keeps it under MAX_BYTES
        size = compact_copy(tmp, final, {GOLDEN_METADATA_NAME: meta}, inputs=[elf], drop_topics=FOXGLOVE_TOPICS)
    finally:
        tmp.unlink(missing_ok=True)
    if size > MAX_BYTES:
        print(f"warning: {final} is {size} B, over the {MAX_BYTES} B limit for golden files; "
              "shorten the run (--duration)", file=sys.stderr)
    return {"file": str(final), "bytes": size, "steps": result.timing.get("steps"),
            "rms_position_error_m": result.metrics.get("rms_position_error_m"),
            "step_cycles_max": result.timing.get("step_cycles_max")}


def run(args) -> int:
    from ..errors import ConfigError
    from ..paths import ROBOT_ELF
    from ..session import DEFAULT_ELF

    runs = [r for r in GOLDEN_RUNS if args.only is None or args.only in r.name]
    if not runs:
        raise ConfigError(f"--only {args.only!r} matches none of {', '.join(r.name for r in GOLDEN_RUNS)}",
                          "give part of one of those names")
    elfs = {"serial": Path(args.firmware or DEFAULT_ELF), "pins": Path(args.robot_firmware or ROBOT_ELF)}
    for io, flag in (("serial", "--firmware"), ("pins", "--robot-firmware")):
        if any(r.io == io for r in runs) and not elfs[io].exists():
            raise ConfigError(f"firmware ELF {elfs[io]} not found", f"build it with 'make build' (or pass {flag})")
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out} is a file, not a folder", "give the folder the golden recordings go to "
                          "(default recordings/golden)")
    written = []
    for r in runs:
        if args.duration:
            r = replace(r, duration_s=args.duration)
        d = make_golden(r, args.out, elfs[r.io])
        written.append(d)
        if not args.json:
            print(f"wrote {d['file']}: {d['bytes']} B, {d['steps']} steps, rms position error "
                  f"{d['rms_position_error_m']:.4g} m, step cycles max {d['step_cycles_max']}")
    if args.json:
        json.dump(written, sys.stdout, indent=2)
        sys.stdout.write("\n")
    return 0
