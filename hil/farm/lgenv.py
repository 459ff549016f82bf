"""The serial port of labgrid's pytest target (``pytest --lg-env FILE``), for the rig's ``hil_session`` fixture.

The environment's target ('main', else its only one) names a RemotePlace, a NetworkSerialPort or a local
RawSerialPort / USBSerialPort. A RemotePlace is acquired for the test run when this user does not hold it
yet (labgrid's target needs it acquired before it is made) and released at the end; its resources come from
the coordinator through labgrid's own RemotePlaceManager, as in any labgrid test.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

from .client import FarmClient, FarmError


def labgrid_env(config):
    """The labgrid Environment of ``--lg-env`` (or LG_ENV) in this pytest run, or None."""
    try:
        from labgrid.pytestplugin.hooks import LABGRID_ENV_KEY
    except ImportError:
        return None
    return config.stash.get(LABGRID_ENV_KEY, None)


def _role(env) -> str:
    targets = env.config.get_targets()
    if "main" in targets:
        return "main"
    if len(targets) == 1:
        return next(iter(targets))
    raise FarmError(f"the labgrid environment {env.config_file} has targets {', '.join(sorted(targets))} and no 'main'",
                    "name the one hil_session uses 'main'")


def _remote_place(env, role: str) -> str | None:
    from labgrid.factory import target_factory

    resources, _ = target_factory.normalize_config(env.config.get_targets()[role])
    return next(iter(resources.get("RemotePlace", {})), None)       # {place name: (args,)}


def _port_of(target) -> str:
    from labgrid.exceptions import NoResourceFoundError
    from labgrid.resource import NetworkSerialPort, RawSerialPort

    for cls in (NetworkSerialPort, RawSerialPort):
        try:
            res = target.get_resource(cls, wait_avail=False)
        except NoResourceFoundError:
            continue
        if isinstance(res, NetworkSerialPort):
            return f"rfc2217://{res.host}:{res.port}?ign_set_control"
        return res.port
    raise FarmError(f"labgrid target {target.name} has no serial port (NetworkSerialPort or RawSerialPort)",
                    "add one to the environment, or its place's match")


@contextlib.contextmanager
def env_port(env) -> Iterator[str]:
    """The target's serial port for the length of the test run (its place held meanwhile)."""
    role = _role(env)
    place = _remote_place(env, role)
    coordinator = env.config.get_option("coordinator_address", None) if place else None
    acquired = False
    if place:
        with FarmClient(coordinator) as client:        # closed before labgrid opens its own session
            acquired = client.acquire(place)
            client.serial_port(place)                  # its exporter serves it before labgrid looks
            coordinator = client.address
    try:
        yield _port_of(env.get_target(role))
    finally:
        if acquired:
            _release(place, coordinator)


def _release(place: str, coordinator: str) -> None:
    """Release through labgrid's own session when the target made one (gRPC's asyncio client takes one event
    loop a process: a second connection beside it does not connect), else through a connection of our own."""
    from labgrid.remote.generated import labgrid_coordinator_pb2 as pb2
    from labgrid.resource.remote import RemotePlaceManager

    session = getattr(RemotePlaceManager.get(), "session", None)
    with contextlib.suppress(Exception):
        if session is not None and not session.stopping.is_set():
            session.loop.run_until_complete(session.stub.ReleasePlace(pb2.ReleasePlaceRequest(placename=place)))
            session.loop.run_until_complete(session.sync_with_coordinator())
            return
        with FarmClient(coordinator) as client:
            client.release(place)
