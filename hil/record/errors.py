"""The one error of the recording package: what went wrong with which file, and the fix."""

from __future__ import annotations

from hil.errors import HilError


class RecordingError(HilError):
    """A recording could not be written or read (missing, not MCAP, empty, disk full, bad input)."""
