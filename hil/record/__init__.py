"""MCAP recording of HIL sessions: channel table, writer, reader, info and recovery.

``Recorder`` writes a session; ``open_recording`` reads one back (complete or
cut short by a kill); ``recover`` rewrites a truncated file as a complete one;
``info`` summarises a file for people and for ``hil info``.

May import: hil's base modules (errors, dialect, protocol); never link, session, check or cli.
"""

from hil.record.channels import RawRecord
from hil.record.errors import RecordingError
from hil.record.info import format_info, info
from hil.record.reader import Recording, Undecoded, default_decoders, open_recording
from hil.record.recover import RecoverReport, recover
from hil.record.writer import Recorder, session_metadata

__all__ = [
    "RawRecord", "Recorder", "Recording", "RecordingError", "RecoverReport", "Undecoded",
    "default_decoders", "format_info", "info", "open_recording", "recover", "session_metadata",
]
