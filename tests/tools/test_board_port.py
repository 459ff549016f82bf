"""Tests marked ``board``: a session over a serial port to a board, the way a rig meets a real Arduino Mega.

``HIL_PORT=/dev/ttyACM0 pytest -m board`` runs them on a flashed Mega; without HIL_PORT they run on the
virtual Mega (conftest's ``board_port``), so ``make test`` always runs them and they never skip.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import ROOT
from helpers.waits import wait_s

# a board runs in real time on a machine shared with other jobs: the deadline criteria are open here,
# the loop itself (tracking, identity, replies) is judged
REALTIME_OPEN = ["--max-deadline-miss-fraction", "1", "--min-reply-fraction", "0.5"]


@pytest.mark.board
def test_a_session_on_the_board_port_closes_the_loop(board_port, tmp_path):
    rec = tmp_path / "board.mcap"
    done = subprocess.run([sys.executable, "-m", "hil", "run", "--profile", "paper", "--target", board_port,
                           "--duration", "2", "--quiet", "--json", "--record", str(rec), *REALTIME_OPEN],
                          cwd=ROOT, capture_output=True, text=True, timeout=wait_s(180))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["ok"] and out["board"] == "avr" and out["steps"] == 200
    assert out["replies"] >= 100 and out["rms_position_error_m"] < 0.10
    assert rec.stat().st_size > 0


def test_the_board_marker_is_registered_and_used():
    """The marker means something: registered in pyproject and carried by at least one test here."""
    import tomllib

    markers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]["markers"]
    assert any(m.startswith("board:") and "HIL_PORT" in m and "virtual" in m for m in markers)
    assert test_a_session_on_the_board_port_closes_the_loop.pytestmark[0].name == "board"
