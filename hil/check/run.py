"""``run_check``: replay into a build if asked, compute the figures, compare them, return the report."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from .checks import (CheckItem, CheckReport, coverage_items, discrete_checks, link_loss_items, measured_checks,
                     numerics_checks, resource_checks, timing_checks, tracking_checks)
from .pins import pin_output_items, pin_reading_items
from .figures import figures, timing_deltas
from .loading import CheckError, load_run
from .rerun import closed_loop_tracking
from .tolerances import Tolerances


@dataclass
class CheckConfig:
    """What to check against what."""

    file: Path
    firmware: Path | None = None        # replay the file into this ELF under simavr first
    baseline: Path | None = None
    tolerances: Path | None = None
    keep_replay: Path | None = None     # keep the fresh replay's recording here
    overwrite: bool = False             # replace an existing keep_replay file
    until_s: float | None = None        # check only frames up to this time (file and baseline alike)
    max_slowdown_pct: float | None = None   # None: [timing] vs_baseline_pct of the tolerances
    allow_truncated: bool = False       # a truncated recording checked up to its last chunk passes (else fails)


def run_check(cfg: CheckConfig) -> CheckReport:
    """Check ``cfg.file`` (or its fresh replay into ``cfg.firmware``) against tolerances and a baseline.

    With ``--firmware`` and no ``--baseline`` the recording itself is the baseline: the same bytes
    into the recording's own build give the same cycles, so the new build is compared step by step."""
    pct = cfg.max_slowdown_pct
    if pct is not None and not (math.isfinite(pct) and pct >= 0):
        raise CheckError(f"--max-slowdown {pct:g} is not a percentage >= 0", "give e.g. --max-slowdown 2")
    tol = Tolerances.load(cfg.tolerances).with_timing_pct(pct)
    notes: list[str] = []
    if not Path(cfg.file).exists():
        raise CheckError(f"recording {cfg.file} does not exist", "check the path")
    if cfg.baseline is not None and not Path(cfg.baseline).exists():
        raise CheckError(f"baseline {cfg.baseline} does not exist", "give a golden recording (recordings/golden/)")
    baseline = cfg.baseline
    if baseline is None and cfg.firmware is not None:
        baseline = Path(cfg.file)
        notes.append(f"baseline: the recording itself ({cfg.file}), as no --baseline was given")
    target = Path(cfg.file)
    tmpdir = None
    if cfg.firmware is not None:
        if not Path(cfg.firmware).exists():
            raise CheckError(f"firmware ELF {cfg.firmware} does not exist", "build it (make build) or fix the path")
        from ..replay import FirmwareCrashed, ReplayConfig, replay

        tmpdir = tempfile.TemporaryDirectory(prefix="hil-check-")
        target = Path(cfg.keep_replay) if cfg.keep_replay else Path(tmpdir.name) / "replay.mcap"
        try:
            res = replay(ReplayConfig(source=Path(cfg.file), target="sim", out=target, elf=Path(cfg.firmware),
                                      until_s=cfg.until_s, overwrite=cfg.overwrite))
        except FirmwareCrashed as exc:
            tmpdir.cleanup()
            return crash_report(cfg, baseline, tol, exc, "replay", notes)
        except CheckError:
            raise
        except UserError as exc:
            raise CheckError(f"replaying {cfg.file} into {cfg.firmware} failed: {exc.problem}", exc.fix)
        notes.append(f"replayed {res.frames_sent} sensor frames into {cfg.firmware} under simavr "
                     f"({res.actuators} replies, {res.wall_s:.1f} s)")
        notes.extend(res.notes)
    replies: list[CheckItem] = []
    try:
        run = load_run(target, cfg.until_s)
        fig = figures(run, tol, Path(cfg.firmware) if cfg.firmware else None)
        if cfg.firmware is not None:
            replies = [unanswered_frames(run, load_run(Path(cfg.file), cfg.until_s))]
            replies += pin_output_items(run, load_run(Path(cfg.file), cfg.until_s))
            src = load_run(Path(cfg.file))
            # the replay is open loop (the plant does not answer it): tracking comes from a fresh
            # closed-loop session of the new build with the recording's own settings
            if not replies[0].passed:
                notes.append("tracking: no closed-loop re-run, as the build left replayed frames unanswered")
            else:
                try:
                    fig["tracking"] = closed_loop_tracking(src, Path(cfg.firmware), cfg.until_s, notes)
                except FirmwareCrashed as exc:
                    return crash_report(cfg, baseline, tol, exc, "closed-loop re-run", notes)
            if src.truncated:
                fig["run"]["truncated"] = True
                fig["run"]["damage"] = src.damage
    finally:
        if tmpdir is not None:
            tmpdir.cleanup()
    if fig["run"]["truncated"]:
        notes.append(f"the recording is truncated ({fig['run']['damage']}): checked up to its last complete chunk")
        replies.insert(0, CheckItem("recording.complete", "recording", cfg.allow_truncated, None, None,
                                    f"the recording is truncated ({fig['run']['damage']}): "
                                    + ("checked up to its last complete chunk, as --allow-truncated asks"
                                       if cfg.allow_truncated else "what it lost is unchecked; give "
                                       "--allow-truncated to judge the part that survived")))
    base = deltas = None
    if baseline is not None:
        brun = load_run(Path(baseline), cfg.until_s)
        base = figures(brun, tol)
        deltas = timing_deltas(run, brun)
        for key in ("scenario", "controller"):
            a, b = fig["run"].get(key), base["run"].get(key)
            if a and b and a != b:
                raise CheckError(f"the baseline's {key} is {b}, the recording's {a}",
                                 f"pick the golden recording of {a} (recordings/golden/)")
    items = (replies + link_loss_items(fig) + pin_reading_items(run, tol) + numerics_checks(fig, base, tol) + discrete_checks(fig, tol) + timing_checks(fig, base, tol) + measured_checks(fig, base, tol)
             + resource_checks(fig, base, tol) + tracking_checks(fig, base, tol) + coverage_items(fig, tol))
    if fig["run"]["actuators"] == 0:
        raise CheckError(f"{target} holds no HIL_ACTUATOR replies to check", "record a session that ran")
    return CheckReport(file=str(cfg.file), baseline=str(baseline) if baseline else None,
                       firmware=str(cfg.firmware) if cfg.firmware else None, tolerances_version=tol.version,
                       items=items, figures=fig, baseline_figures=base, notes=notes, timing_deltas=deltas)


def unanswered_frames(replayed, source) -> CheckItem:
    """Sensor frames the recording's build answered and the new build did not, in the replay (must be 0).

    Catches a build that reset or hung too close to the end for its next HEARTBEAT to show it."""
    answered = {int(m["time_us"]) for m in replayed.actuators}
    missing = [int(m["time_us"]) for m in source.actuators if int(m["time_us"]) not in answered]
    detail = "sensor frames the recording's build answered and this build did not"
    if missing:
        detail += f" (first at {missing[0] / 1e6:.2f} s frame time): it may have reset, hung or stopped"
    return CheckItem("firmware.unanswered_frames", "crash", not missing, float(len(missing)), 0.0, detail)


def crash_report(cfg: CheckConfig, baseline, tol: Tolerances, exc, during: str, notes: list[str]) -> CheckReport:
    """The report of a build that reset or stopped: one failing item saying at which step, exit 1."""
    detail = (f"during the {during}: after {exc.step} answered sensor frames"
              + (f" (last at {exc.frame_time_s:.2f} s frame time)" if exc.frame_time_s is not None else "")
              + f"; {exc.simavr}")
    item = CheckItem("firmware.ran_to_the_end", "crash", False, float(exc.step), None, detail)
    fig = {"numerics": {}, "timing": {}, "tracking": {"available": False},
           "resources": {"flash_bytes": None, "sram_static_bytes": None, "stack_high_water_bytes": None,
                         "sizes_from": None},
           "run": {"crashed": True, "crash_step": exc.step, "crash_frame_time_s": exc.frame_time_s,
                   "simavr": exc.simavr}}
    return CheckReport(file=str(cfg.file), baseline=str(baseline) if baseline else None,
                       firmware=str(cfg.firmware), tolerances_version=tol.version, items=[item], figures=fig,
                       baseline_figures=None, notes=notes + [str(exc)])
