"""The one error class of the benchmarks: what could not be measured and how to fix it."""

from __future__ import annotations

from hil.errors import HilError


class BenchError(HilError):
    """A benchmark could not run: missing build, missing tool, unreadable baseline."""
