"""Errors the rig reports to people: each says what happened and what to do.

The command line prints ``str(error)`` as one line and exits with ``exit_code``
(2: could not run or check); ``--debug`` shows the traceback as well.
"""

from __future__ import annotations


class HilError(RuntimeError):
    """Base of the rig's user-facing errors."""

    exit_code = 2

    def __init__(self, problem: str, fix: str | None = None):
        super().__init__(problem if not fix else f"{problem}; {fix}")
        self.problem = problem
        self.fix = fix


class HandshakeError(HilError):
    """The firmware did not answer the handshake, or answered with the wrong identity."""


class LinkTimeout(HilError):
    """A wait on the link ran out: the session ends instead of hanging."""


class ConfigError(HilError):
    """A command-line value or configuration is out of range or unknown."""


class SessionFailed(HilError):
    """The session ran but ended in a failure the user must look at (exit 1)."""

    exit_code = 1
