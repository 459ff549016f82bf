"""Recorder: writes every exchange of a HIL session to one MCAP file.

log_time is the session's sim/link time in ns (deterministic in lockstep);
publish_time is host CLOCK_MONOTONIC ns. The open chunk is flushed from the
write path at least every ``flush_interval_s`` of wall time, so a killed
session loses at most that much; an OSError (disk full) becomes RecordingError
and leaves every flushed chunk readable (``open_recording`` sees truncated=True).

The file is written under its partial name (``run.partial.mcap``, see
hil.record.output) and takes its own name only at ``close()`` (commit): an
existing file of that name is refused unless ``overwrite``, and is never
replaced by a session that could not run or was interrupted (exit 2 or 130:
the partial is kept beside it); a session that ran to a verdict, pass or
fail (exit 0 or 1), takes the name.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType

from hil.record.channels import (
    EVENTS, JSON_CHANNELS, LOG_LEVELS, RAW_CHANNELS, SESSION_METADATA_NAME, ChannelSpec,
    MavlinkLayout, encode_raw, mavlink_layout, mavlink_payload, mavlink_schema_name,
    mavlink_topic, JSONSCHEMA_ENCODING, JSON_ENCODING,
)
from hil.record.errors import RecordingError
from hil.record.mcap_fast import FastWriter
from hil.record.output import OutputError, OutputFile

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
PROFILE = ""
LIBRARY = "mecanum-hil hil.record"
_JSON = json.JSONEncoder(separators=(",", ":"))      # json.dumps(payload, separators=...) without a new encoder per call
_PLAIN_JSON = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False)


def _str_keys(obj) -> bool:
    """True when every dict inside ``obj`` (through dicts, lists and tuples) has only str keys."""
    if isinstance(obj, dict):
        return all(type(k) is str and _str_keys(v) for k, v in obj.items())
    if isinstance(obj, (list, tuple)):
        return all(_str_keys(v) for v in obj if isinstance(v, (dict, list, tuple)))
    return True


def plain_json(payload: Any) -> bytes | None:
    """``payload`` as compact JSON when it holds only JSON's own values (dicts with str keys, lists,
    tuples, str, int, finite floats, bool, None), else None: then it needs converting first (NaN, numpy
    arrays, dataclasses). For such a payload the bytes equal json.dumps of its plain-value copy."""
    try:
        data = _PLAIN_JSON.encode(payload)
    except (TypeError, ValueError):
        return None
    return data.encode() if _str_keys(payload) else None


def check_metadata(name: str, data: dict[str, str]) -> dict[str, str]:
    """MCAP metadata must map str to str: RecordingError naming the first bad entry."""
    if not isinstance(data, dict):
        raise RecordingError(f"metadata {name!r} is a {type(data).__name__}, not a dict",
                             "pass a dict of str to str")
    for key, value in data.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise RecordingError(f"metadata {name!r} entry {key!r}: {value!r} is not str -> str",
                                 "convert values with str() or json.dumps() before recording")
    return data


def session_metadata(**values: Any) -> dict[str, str]:
    """The hil.session metadata as MCAP wants it: str values (dicts/lists as JSON, None as "")."""
    out: dict[str, str] = {}
    for key, value in values.items():
        if isinstance(value, str):
            out[key] = value
        elif value is None:
            out[key] = ""
        elif isinstance(value, (dict, list, tuple)):
            out[key] = json.dumps(value, sort_keys=True)
        else:
            out[key] = str(value)
    return out


class Recorder:
    """An MCAP writer for one session: raw link bytes, MAVLink JSON, fixed JSON channels, events.

    Not thread-safe: call it from one thread (or hold a lock around it)."""

    def __init__(self, path: str | Path, metadata: dict[str, str] | None = None,
                 flush_interval_s: float = 1.0, compression: str = "zstd",
                 chunk_size: int = 1024 * 1024, overwrite: bool = False, inputs=()):
        if compression not in _COMPRESSION:
            raise RecordingError(f"compression {compression!r} is unknown",
                                 f"use one of {', '.join(_COMPRESSION)}")
        if not flush_interval_s > 0:
            raise RecordingError(f"flush_interval_s={flush_interval_s} is not positive",
                                 "pass a flush interval in seconds, e.g. 1.0")
        if metadata is not None:
            check_metadata(SESSION_METADATA_NAME, metadata)
        self.path = Path(path)
        self._flush_interval_ns = int(flush_interval_s * 1e9)
        self._failed: str | None = None
        self._closed = False
        self.kept: Path | None = None      # where a failed recording was kept (close(commit=False))
        try:
            self._out = OutputFile(self.path, overwrite=overwrite, inputs=inputs, what="recording",
                                   keep_failed=True)
        except OutputError as exc:
            raise RecordingError(exc.problem, exc.fix) from None
        self.partial = self._out.partial   # the file being written until close() commits it
        self._file = self._out.file
        self._writer = FastWriter(self._file, chunk_size=chunk_size,
                              compression=_COMPRESSION[compression], enable_data_crcs=True)
        self._channel_ids: dict[str, int] = {}
        self._schema_ids: dict[str, int] = {}
        self._layouts: dict[tuple[str, str], tuple[int, MavlinkLayout]] = {}
        self.messages_written = 0
        self.events_written = 0            # /events records (the reason a session failed, among others)
        try:
            self._guard(self._writer.start, PROFILE, LIBRARY)
            if metadata is not None:
                self._guard(self._writer.add_metadata, SESSION_METADATA_NAME, dict(metadata))
            self._guard(self._writer.flush)
        except RecordingError:
            self.close(commit=False)
            raise
        self._next_flush_ns = time.monotonic_ns() + self._flush_interval_ns

    # -- plumbing -----------------------------------------------------------------
    def _guard(self, fn, *args):
        """Run one mcap writer call; OSError -> RecordingError, and the recorder stops."""
        if self._failed is not None:
            raise RecordingError(f"recording {self.path} stopped after an earlier write error "
                                 f"({self._failed})", "free disk space and start a new recording")
        if self._closed:
            raise RecordingError(f"recording {self.path} is closed",
                                 "write before close(), or open a new Recorder")
        try:
            return fn(*args)
        except OSError as exc:
            self._failed = exc.strerror or str(exc)
            raise self._write_error() from None

    def _write_error(self) -> RecordingError:
        return RecordingError(f"writing recording {self.partial} failed: {self._failed}",
                              f"free disk space (or record elsewhere); what was flushed before is kept "
                              f"and readable, 'hil recover {self.partial} {self.path}' makes it complete")

    def _schema_id(self, name: str, schema: dict[str, Any] | None) -> int:
        if schema is None:
            return 0
        sid = self._schema_ids.get(name)
        if sid is None:
            sid = self._guard(self._writer.register_schema, name, JSONSCHEMA_ENCODING,
                              json.dumps(schema).encode())
            self._schema_ids[name] = sid
        return sid

    def _channel(self, spec: ChannelSpec) -> int:
        cid = self._channel_ids.get(spec.topic)
        if cid is None:
            sid = self._schema_id(spec.schema_name, spec.schema)
            cid = self._guard(self._writer.register_channel, spec.topic, spec.message_encoding,
                              sid, dict(spec.metadata))
            self._channel_ids[spec.topic] = cid
        return cid

    def _add(self, channel_id: int, log_ns: int, data: bytes, publish_ns: int) -> None:
        if self._failed is not None or self._closed:
            self._guard(lambda: None)  # raises the right error
        if log_ns < 0 or publish_ns < 0:
            raise RecordingError(f"time stamp log_ns={log_ns} publish_ns={publish_ns} is negative",
                                 "MCAP times are unsigned ns; start sim time at 0")
        try:
            self._writer.add_message(channel_id, log_ns, data, publish_ns)
            self.messages_written += 1
            now = time.monotonic_ns()
            if now >= self._next_flush_ns:
                self._writer.flush()
                self._next_flush_ns = now + self._flush_interval_ns
        except OSError as exc:
            self._failed = exc.strerror or str(exc)
            raise self._write_error() from None

    @staticmethod
    def _dumps(payload: dict[str, Any]) -> bytes:
        try:
            return _JSON.encode(payload).encode()
        except (TypeError, ValueError) as exc:
            raise RecordingError(f"payload is not JSON-serialisable: {exc}",
                                 "pass plain dicts of numbers, strings and lists "
                                 "(convert numpy arrays with .tolist())") from None

    # -- public write API -----------------------------------------------------------
    def raw(self, direction: str, data: bytes, host_ns: int, link_ns: int,
            cycles: list[int] | None = None) -> None:
        """Record raw link bytes ('tx' rig->firmware, 'rx' firmware->rig); cycles: AVR cycle per byte.

        The payload keeps link_ns signed; the MCAP log time is link_ns clamped at 0 (MCAP
        times are unsigned), so bytes stamped just before the time origin still record."""
        spec = RAW_CHANNELS.get(direction)
        if spec is None:
            encode_raw(direction, b"", 0, 0)  # raises the direction error
        cid = self._channel_ids.get(spec.topic) or self._channel(spec)
        payload = encode_raw(direction, data, host_ns, link_ns, cycles)
        self._add(cid, link_ns if link_ns > 0 else 0, payload, host_ns)

    def write(self, spec: ChannelSpec, data: bytes, log_ns: int) -> None:
        """Record already-encoded bytes on the channel ``spec`` (registered on first use): for channel
        families built elsewhere, such as the Foxglove ones (hil.record.foxglove)."""
        cid = self._channel_ids.get(spec.topic) or self._channel(spec)
        self._add(cid, log_ns, data, time.monotonic_ns())

    def mavlink(self, direction: str, msg: Any, log_ns: int) -> None:
        """Record a pymavlink message as JSON on /mavlink/<direction>/<NAME>."""
        key = (direction, msg.get_type())
        entry = self._layouts.get(key)
        if entry is None:
            topic = mavlink_topic(direction, key[1])
            layout = mavlink_layout(msg)
            spec = ChannelSpec(topic, JSON_ENCODING, mavlink_schema_name(layout.name),
                               layout.schema, f"MAVLink {layout.name} {direction}")
            entry = (self._channel(spec), layout)
            self._layouts[key] = entry
        cid, layout = entry
        self._add(cid, log_ns, self._dumps(mavlink_payload(layout, msg)), time.monotonic_ns())

    def json(self, topic: str, payload: dict[str, Any], log_ns: int) -> None:
        """Record a dict on one of the fixed JSON channels (/plant/truth, /reference/step, /events)."""
        spec = JSON_CHANNELS.get(topic)
        if spec is None:
            raise RecordingError(f"JSON topic {topic!r} is not a fixed channel",
                                 f"use one of {', '.join(JSON_CHANNELS)} (MAVLink: mavlink())")
        if not isinstance(payload, dict):
            raise RecordingError(f"payload for {topic} is a {type(payload).__name__}",
                                 "pass a dict")
        cid = self._channel_ids.get(topic) or self._channel(spec)
        self._add(cid, log_ns, self._dumps(payload), time.monotonic_ns())

    def event(self, level: int | str, text: str, log_ns: int, name: str = "hil",
              file: str = "", line: int = 0) -> None:
        """Record a foxglove.Log event (fault, reset, parameter change); level 1 DEBUG..5 FATAL."""
        if isinstance(level, str):
            if level.upper() not in LOG_LEVELS:
                raise RecordingError(f"event level {level!r} is unknown",
                                     f"use 1..5 or one of {', '.join(LOG_LEVELS)}")
            level = LOG_LEVELS[level.upper()]
        if not (isinstance(level, int) and 1 <= level <= 5):
            raise RecordingError(f"event level {level!r} is out of range",
                                 "use 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL")
        sec, nsec = divmod(int(log_ns), 1_000_000_000)
        payload = {"timestamp": {"sec": sec, "nsec": nsec}, "level": level, "message": str(text),
                   "name": name, "file": file, "line": int(line)}
        self.json(EVENTS.topic, payload, log_ns)
        self.events_written += 1

    def metadata(self, name: str, data: dict[str, str]) -> None:
        """Add an MCAP metadata record (str -> str); written at once, outside chunks."""
        self._guard(self._writer.add_metadata, name, dict(check_metadata(name, data)))

    def poll(self) -> None:
        """Flush if the interval has run out; call from an idle loop so a quiet session's tail
        does not wait for the next write."""
        if time.monotonic_ns() >= self._next_flush_ns and not self._closed:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and push everything written so far to the OS."""
        self._guard(self._writer.flush)
        self._next_flush_ns = time.monotonic_ns() + self._flush_interval_ns

    def close(self, commit: bool | None = None) -> Path | None:
        """Write the summary and footer, close the file and give it its own name; returns where
        the recording is. ``commit`` None: commit unless an exception is on its way up (close()
        in a ``finally`` of a session that could not run keeps the old file), except one with
        exit code 1 (SessionFailed: the session ran to a failing verdict, and its recording is
        the evidence). Not committed (or after a
        write error): the recording stays under its partial name, ``self.kept`` (removed if it
        holds nothing but the header and the events saying why), the exception in flight gets a note saying where, and the file of
        the final name, if any, is untouched."""
        if self._closed:
            return self.path if self._out.state == "committed" else self.kept
        in_flight = sys.exc_info()[1]
        if commit is None:
            commit = in_flight is None or getattr(in_flight, "exit_code", None) == 1
        failed = self._failed
        try:
            if failed is None:
                self._guard(self._writer.finish)
                self._guard(self._file.flush)
        except RecordingError as exc:
            commit, in_flight = False, exc
            raise
        finally:
            self._closed = True
            if commit and self._failed is None:
                self._out.commit()
            else:
                # a header with at most the events that say why it failed is no recording (an
                # absent port, a binary that exits): the error line says why, no stub is left
                self._out.keep_failed = self.messages_written > self.events_written
                self.kept = self._out.abandon()
                if self.kept is not None and in_flight is not None and str(self.kept) not in str(in_flight):
                    in_flight.add_note(kept_note(self.kept, self.path))
        return self.path if self._out.state == "committed" else self.kept

    @property
    def closed(self) -> bool:
        """True once close() has run."""
        return self._closed

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close(commit=True)
            return
        try:  # finish the file under its partial name, and let the body's exception be the one reported
            self.close(commit=False)
        except RecordingError:
            pass
        if self.kept is not None and not getattr(exc, "__notes__", None) and str(self.kept) not in str(exc):
            exc.add_note(kept_note(self.kept, self.path))


def kept_note(kept: Path, path: Path) -> str:
    """The sentence a failed command adds to its error: where its recording is, how to make it whole."""
    return (f"what was recorded is kept in {kept} ({path} is left as it was); "
            f"'hil recover {kept} {path}' makes it a complete file")


__all__ = ["Recorder", "check_metadata", "kept_note", "plain_json", "session_metadata"]
