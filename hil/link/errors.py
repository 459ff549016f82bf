"""Errors of the link layer: one line saying what went wrong and how to fix it."""

from __future__ import annotations

from hil.errors import HilError


class LinkError(HilError):
    """A transport could not be opened or failed while in use."""


class BridgeNotBuilt(LinkError):
    """The simavr bridge binary is missing."""


class FirmwareLoadError(LinkError):
    """The bridge refused the firmware file (missing, not an ELF, not AVR, wrong MCU)."""


class BridgeDied(LinkError):
    """The bridge process ended while the link was open."""


class PortError(LinkError):
    """A serial port is absent, busy or not accessible."""


class HostProcessError(LinkError):
    """The firmware's host build is missing or did not announce its pty."""


class LinkClosed(LinkError):
    """The link was used after close()."""
