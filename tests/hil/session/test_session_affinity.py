"""Session(pin_core=True): the loop's thread and its simavr bridge share one core while the session runs, and
the thread gets its cores back afterwards; pin_core=False leaves them alone."""

from __future__ import annotations

import os

import pytest

from hil.session import Session, SessionConfig


def _bridge_pid(session) -> int:
    link = session.link
    while not hasattr(link, "_client"):
        link = link.inner
    return link._client._proc.pid


@pytest.mark.parametrize("pin", (True, False))
def test_rig_and_bridge_on_one_core_while_the_session_runs(pin, avr_elf):
    before = os.sched_getaffinity(0)
    if len(before) < 2:
        pytest.skip("one core only: nothing to pin")
    seen = []
    holder = {}

    def progress(t, total, info):
        if not seen:
            seen.append((os.sched_getaffinity(0), os.sched_getaffinity(_bridge_pid(holder["s"]))))

    session = Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=0.5, elf=avr_elf), progress=progress, pin_core=pin)
    holder["s"] = session
    assert session.run().ok
    rig, bridge = seen[0]
    if pin:
        assert len(rig) == 1 and bridge == rig
    else:
        assert rig == before and bridge == before
    assert os.sched_getaffinity(0) == before
