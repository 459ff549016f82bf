"""pytest plugin: fixtures for writing your own HIL tests against sim, host or a board.

    def test_tracks_the_field(hil_session):
        result = hil_session(duration_s=20)        # hil.settings' defaults: the robot profile on the field, AH2
        assert result.ok, result.failure

Choose the target with ``pytest --hil-target sim|host|/dev/ttyACM0`` (or the
HIL_TARGET environment variable); the default is ``sim``. With labgrid's plugin
(the [farm] extra), ``pytest --lg-env env.yaml`` takes the port from the labgrid
target instead (a RemotePlace is acquired for the run and released after). Every session is
recorded to the test's tmp_path, and its path (a ``pathlib.Path``) is ``result.record``. A field not given takes
hil.settings' default, the same as ``hil run``'s (docs/settings.md).
``result.ok`` is the session verdict (``result.failure`` names the failed criterion);
pass ``verdict=hil.session.VerdictCriteria(...)`` to relax it for a faulted session.
"""

from __future__ import annotations

import os

import pytest

from . import settings

DEFAULT_BAUD = settings.default("baud")


def pytest_addoption(parser):
    group = parser.getgroup("hil", "mecanum-hil sessions")
    group.addoption("--hil-target", default=os.environ.get("HIL_TARGET", "sim"),
                    help="sim, host, or a serial port / pyserial URL for hil_session (default: sim)")
    group.addoption("--hil-baud", type=int, default=int(os.environ.get("HIL_BAUD", DEFAULT_BAUD)),
                    help=f"baud for hil_session on a board (default {DEFAULT_BAUD}, params.toml BAUD)")


@pytest.fixture(scope="session")
def hil_target(request):
    """The target this test run's HIL sessions use; with labgrid's ``--lg-env FILE``, its target's serial port
    (a RemotePlace held for the run: hil.farm.lgenv)."""
    from hil.farm.lgenv import env_port, labgrid_env

    env = labgrid_env(request.config)
    if env is None:
        yield request.config.getoption("--hil-target")
        return
    with env_port(env) as port:
        yield port


@pytest.fixture
def hil_session(request, hil_target, tmp_path):
    """A factory: ``hil_session(**SessionConfig fields) -> SessionResult`` (recorded under tmp_path)."""
    from hil.session import Session, SessionConfig

    counter = iter(range(1_000_000))

    def run(**overrides):
        overrides.setdefault("target", hil_target)
        overrides.setdefault("baud", request.config.getoption("--hil-baud"))
        overrides.setdefault("record", tmp_path / f"session-{next(counter)}.mcap")
        return Session(SessionConfig(**overrides)).run()

    return run
