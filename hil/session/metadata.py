"""What a recording says about the session that made it: settings, revisions, hashes (hil.session)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
import time
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__, dialect
from .config import DEFAULT_ELF, DEFAULT_HOST, REPO_ROOT, SessionConfig


def git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=REPO_ROOT,
                             capture_output=True, text=True, timeout=5)
        rev = out.stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO_ROOT,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return (rev + ("-dirty" if dirty else "")) if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def file_sha256(path: Path | None) -> str:
    if path is None or not Path(path).exists():
        return ""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def portable_path(value) -> str:
    """A setting as text; paths inside the checkout relative to it (recordings travel between machines)."""
    if isinstance(value, Path) or (isinstance(value, str) and value.startswith("/")):
        try:
            return str(Path(value).resolve().relative_to(REPO_ROOT))
        except ValueError:
            return str(value)
    return str(value)


#: The body the plant ran (plant.world.config_body): the profile's wheels, mass and wheel layout.
BODY_KEYS: tuple[str, ...] = ("wheel_radius_m", "mass_total_kg", "wheelbase_m", "track_m")

#: The keys of the hil.session metadata record, in the order written: every SessionConfig setting
#: (params and verdict as text) and what the session adds. Readers and tests use this list.
SESSION_METADATA_KEYS: tuple[str, ...] = (
    *(f.name for f in dataclasses.fields(SessionConfig)),
    "git_revision", "dialect_hash", "firmware_file", "firmware_sha256", "rig_version",
    *BODY_KEYS, "started_utc", "started_unix_ns")


def utc_text(unix_ns: int) -> str:
    """ISO 8601 in UTC to the microsecond, e.g. 2026-12-24T13:50:01.123456Z."""
    return datetime.fromtimestamp(unix_ns / 1e9, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def session_metadata(cfg: SessionConfig, started_unix_ns: int | None = None) -> dict[str, str]:
    """The hil.session metadata record of a session with these settings; ``started_unix_ns``: the
    wall-clock instant the session started (default now). Log times stay session time (from 0), so
    the date is here."""
    fw_file = (cfg.elf or DEFAULT_ELF) if cfg.kind == "sim" else (
        (cfg.host_binary or DEFAULT_HOST) if cfg.kind == "host" else None)
    meta = {k: portable_path(v) for k, v in dataclasses.asdict(cfg).items() if k not in ("params", "verdict")}
    meta["verdict"] = json.dumps(dataclasses.asdict(cfg.verdict), sort_keys=True)
    meta.update(params=";".join(f"{k}={v}" for k, v in sorted(cfg.params.items())),
                git_revision=git_revision(), dialect_hash=f"0x{dialect.dialect_hash():08x}",
                firmware_file=portable_path(fw_file or ""), firmware_sha256=file_sha256(fw_file),
                rig_version=__version__)
    from plant.world import config_body

    meta.update({k: repr(float(v)) for k, v in config_body(cfg.world_config()).items()})
    started = time.time_ns() if started_unix_ns is None else int(started_unix_ns)
    meta.update(started_utc=utc_text(started), started_unix_ns=str(started))
    return meta


def jsonable(obj):
    """Dataclasses, numpy arrays and tuples as plain JSON values."""
    if dataclasses.is_dataclass(obj):
        return {k: jsonable(v) for k, v in dataclasses.asdict(obj).items()}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, float) and obj != obj:
        return None
    return obj
