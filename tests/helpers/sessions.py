"""Shared test scaffolding: a short recorded simavr session and the ``hil`` command line in a subprocess."""
from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def record_sim_session(folder: Path, avr_elf: Path, duration_s: float) -> Path:
    """Record a rect AH2 session of ``duration_s`` under simavr, from a copy of the ELF (tests may rebuild it)."""
    from hil.session import Session, SessionConfig

    elf = folder / "fw.elf"
    shutil.copy(avr_elf, elf)
    path = folder / "run.mcap"
    Session(SessionConfig(profile="paper", target="sim", scenario="rect", controller="ah2", duration_s=duration_s, record=path,
                          elf=elf)).run()
    return path


def hil(*args, preexec_fn=None) -> subprocess.CompletedProcess:
    """``python -m hil ARGS`` from the checkout, output captured."""
    return subprocess.run([sys.executable, "-m", "hil", *map(str, args)], capture_output=True, text=True, cwd=ROOT,
                          preexec_fn=preexec_fn, timeout=600)


def wait_for(pred, timeout_s: float, what: str) -> None:
    """Poll ``pred`` until it holds; a test failure naming ``what`` after ``timeout_s`` (generous: load)."""
    import pytest

    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if pred():
            return
        time.sleep(0.02)
    pytest.fail(f"timed out waiting for {what}")
