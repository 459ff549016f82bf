"""The farms the farm tests share (module scope): see helpers/farm.py."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers.farm import HEX, ROOT, RunningFarm, kill_leftovers


@pytest.fixture(scope="module")
def hex_file() -> Path:
    if not HEX.exists():
        pytest.fail(f"{HEX.relative_to(ROOT)} is missing: run 'make build' (make test does it)")
    return HEX


@pytest.fixture(scope="module")
def farm(hex_file):
    """`hil farm up --virtual 2 --load HEX`: places mega-0 and mega-1 running the firmware."""
    running = RunningFarm("--virtual", "2", "--load", str(hex_file))
    yield running
    kill_leftovers(running)


@pytest.fixture(scope="module")
def bare_farm(hex_file):
    """`hil farm up --virtual 1 --prefix bench`: one erased board (place bench-0), for a flash."""
    running = RunningFarm("--virtual", "1", "--prefix", "bench")
    yield running
    kill_leftovers(running)
