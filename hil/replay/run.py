"""``replay``: open the recording, cut its records, pick the target's module, record what comes back."""

from __future__ import annotations

import time
from pathlib import Path

from .. import dialect
from ..params import DEFAULT_BAUD
from .core import (ReplayConfig, ReplayError, ReplayResult, _Output, _replay_host, _replay_reference, _sha256, cut_records,
                   read_tx_records)
from .pins import read_board_sensors


def _source_metadata(recording, cfg: ReplayConfig, firmware: str) -> dict[str, str]:
    session = recording.metadata.get("hil.session", {})
    return {"source_file": str(Path(cfg.source).resolve()), "source_sha256": _sha256(cfg.source),
            "source_truncated": str(recording.truncated), "target": cfg.target,
            "firmware_file": firmware, "firmware_sha256": _sha256(Path(firmware)) if firmware else "",
            "dialect_hash": f"0x{dialect.dialect_hash():08x}",
            "source_session": session, "rate_hz": session.get("rate_hz", "100.0"), "io": session.get("io") or "serial",
            "baud": str(cfg.baud or session.get("baud", str(DEFAULT_BAUD))),
            "rig_version": __import__("hil").__version__}


def replay(cfg: ReplayConfig, recording=None) -> ReplayResult:
    """Replay ``cfg.source`` into ``cfg.target``; records into ``cfg.out`` if given."""
    from ..record import open_recording

    cfg.validate()
    rec = recording if recording is not None else open_recording(cfg.source)
    all_records = read_tx_records(rec)
    records = cut_records(all_records, cfg.until_s)
    if not records:
        raise ReplayError(f"no rig->firmware bytes before {cfg.until_s:g} s in {cfg.source}", "give a later --until")
    wall0 = time.monotonic()
    result = ReplayResult(source=str(cfg.source), target=cfg.target, out=str(cfg.out) if cfg.out else None,
                          source_truncated=rec.truncated)
    result.replies = []            # not a field: the replies themselves stay out of --json
    result.source_io = rec.metadata.get("hil.session", {}).get("io") or "serial"
    if rec.truncated:
        result.notes.append(f"source is truncated ({rec.damage}); replaying its {len(records)} complete tx records")
    if cfg.target == "sim":
        from ..paths import FIRMWARE_ELF, ROBOT_ELF

        pins = rec.metadata.get("hil.session", {}).get("io") == "pins"      # the robot board's build by default
        firmware = str(Path(cfg.elf or (ROBOT_ELF if pins else FIRMWARE_ELF)))
    elif cfg.target == "host":
        from ..paths import HOST_BINARY

        firmware = str(Path(cfg.host_binary or HOST_BINARY))
    else:
        firmware = ""
    result.firmware_file = firmware
    result.firmware_sha256 = _sha256(Path(firmware)) if firmware else ""
    out = _Output(cfg.out, _source_metadata(rec, cfg, firmware), cfg.overwrite, (cfg.source, firmware or None))
    try:
        if cfg.target == "reference":
            _replay_reference(records, out, result, read_board_sensors(rec))
        elif cfg.target == "sim":
            from .sim import replay_sim

            replay_sim(rec, records, all_records, cfg, Path(firmware), out, result)
        else:
            _replay_host(records, cfg, Path(firmware), out, result)
    finally:
        out.close()
    result.wall_s = time.monotonic() - wall0
    if cfg.target != "reference":
        from .core import STATUS_LINK_LOSS
        from .match import compare, source_replies

        result.match = compare(source_replies(rec, STATUS_LINK_LOSS), result.replies,
                               cut=cfg.until_s is not None).to_json()
    return result
