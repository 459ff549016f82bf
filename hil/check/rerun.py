"""The closed-loop re-run of a new build with a recording's own settings (tracking under ``--firmware``)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from ..errors import UserError
from .figures import tracking_figures
from .loading import CheckError, RunData, load_run, meta_number
from ..params import DEFAULT_BAUD


def session_config_of(run: RunData, elf: Path, until_s: float | None, record: Path):
    """The SessionConfig a recording was made with (its hil.session metadata), on another ELF."""
    from ..session import SessionConfig

    m = run.session
    if not m.get("scenario"):
        raise CheckError("the recording has no hil.session metadata to re-run it from",
                         "check a recording made by hil run or hil golden")

    def num(key, cast=float, default=None):
        return meta_number(m, "hil.session", key, cast, default)

    params = {k: meta_number({k: v}, "hil.session.params", k)
              for k, v in (kv.split("=", 1) for kv in m.get("params", "").split(";") if "=" in kv)}
    duration = num("duration_s")
    if until_s is not None:
        duration = min(duration, until_s) if duration else until_s
    return SessionConfig(target="sim", scenario=m["scenario"], controller=m.get("controller", "ah2"),
                         uncertainty=num("uncertainty", float, 0.2), variation=m.get("variation", "const"),
                         rate_hz=num("rate_hz", float, 100.0), baud=num("baud", int, DEFAULT_BAUD),
                         duration_s=duration, seed=num("seed", int, 1), elf=elf, record=record,
                         params=params, float64_twin=False, profile=m.get("profile") or "paper",
                         robot_toml=None if m.get("robot_toml") in (None, "", "None") else Path(m["robot_toml"]),
                         io=m.get("io") or "serial", faults=_faults_of(m))


def _faults_of(meta: dict) -> list[str]:
    """The fault specs a recording's session ran with (its metadata's JSON list; [] if absent or unreadable)."""
    import json

    try:
        faults = json.loads(meta.get("faults") or "[]")
    except ValueError:
        return []
    return [str(f) for f in faults] if isinstance(faults, list) else []


def closed_loop_tracking(src: RunData, elf: Path, until_s: float | None, notes: list[str]) -> dict:
    """Tracking figures of ``elf`` in a closed-loop simavr session with the recording's settings."""
    from ..session import Session

    with tempfile.TemporaryDirectory(prefix="hil-check-loop-") as tmp:
        cfg = session_config_of(src, elf, until_s, Path(tmp) / "loop.mcap")
        try:
            res = Session(cfg).run()
        except UserError as exc:
            crash = _as_crash(exc, elf, Path(tmp) / "loop.mcap")
            if crash is not None:
                raise crash from None
            raise CheckError(f"the closed-loop re-run of {elf} failed: {exc.problem}", exc.fix) from None
        notes.append(f"tracking: closed-loop re-run of {elf} ({cfg.scenario}, {cfg.controller}, "
                     f"{res.metrics.get('sim_s', 0):.1f} s, seed {cfg.seed})")
        return tracking_figures(load_run(Path(tmp) / "loop.mcap"))


def _as_crash(exc, elf: Path, record: Path):
    """A FirmwareCrashed for a session error that means the firmware reset or stopped, else None."""
    from ..link.simavr import McuStopped
    from ..replay import FirmwareCrashed

    if not isinstance(exc, McuStopped) and "reset" not in exc.problem:
        return None
    answered, last = 0, None
    try:
        actuators = load_run(record).actuators
        answered, last = len(actuators), (actuators[-1]["time_us"] / 1e6 if actuators else None)
    except CheckError:
        pass
    return FirmwareCrashed(f"{elf} {'stopped' if isinstance(exc, McuStopped) else 'reset'} in a closed-loop session",
                           "a regression of this build: look at the firmware", answered, last, exc.problem)
