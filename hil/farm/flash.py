"""``hil flash --port labgrid:PLACE``: the place held for the flash, its serial port as a local pty for avrdude."""

from __future__ import annotations

import contextlib
from typing import Iterator

from .hold import hold_place, is_farm_target, place_name


@contextlib.contextmanager
def flash_port(port: str, baud: int, coordinator: str | None = None, say=None) -> Iterator[str]:
    """The device avrdude is to open for ``port``: a labgrid place's serial port bridged to a local pty (the
    place acquired, or reused, until the flash ends; released after, whatever happened), else ``port`` itself."""
    if not is_farm_target(port):
        yield port
        return
    from .bridge import PtyBridge

    name = place_name(port)
    with hold_place(name, coordinator) as hold:
        bridge = PtyBridge(hold.url, baud)
        if say is not None:
            say(f"labgrid place {name} {'acquired' if hold.acquired else 'already held by you'} "
                f"on {hold.client.address}: {hold.url} on {bridge.path}")
        try:
            yield bridge.path
        finally:
            bridge.close()
