"""Issue 32 items 6 and 8: ``hil run --realtime --target sim`` keeps emulated time to the wall clock (as
its help says), and the real-time factor does not count the wait for a live viewer (--live-wait)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from conftest import ROOT


def _run(*args: str) -> tuple[dict, float]:
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "hil", "run", "--profile", "paper", "--scenario", "rect",
                        "--target", "sim", "--quiet", "--json", *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    elapsed = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout), elapsed


def test_realtime_under_simavr_is_paced_by_the_wall_clock(avr_elf):
    figures, _ = _run("--realtime", "--duration", "2")
    assert figures["steps"] == 200
    # the last control instant is 1.99 s after the first: no sooner on the wall clock (it was 0.6 s)
    assert figures["wall_s"] >= 1.99
    assert figures["rtf"] <= 2.0 / 1.99          # 2 s of session over at least 1.99 s of wall time


def test_the_real_time_factor_leaves_out_the_wait_for_a_viewer(avr_elf):
    figures, elapsed = _run("--duration", "0.5", "--live", "0", "--live-wait", "5")
    # nobody came: the 5 s wait happened, but not within the session's wall time
    assert elapsed >= 5.0
    assert figures["wall_s"] <= elapsed - 5.0
