"""libFuzzer run of the firmware's frame parser and handlers (tools/fuzz.sh), and its seed corpus.

HIL_FUZZ_SECONDS sets the run length (default 60, what CI runs); the long run is tools/fuzz.sh 3600.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "firmware" / "fuzz"))
import make_corpus  # noqa: E402

CORPUS = ROOT / "firmware" / "fuzz" / "corpus"
FUZZ_SH = ROOT / "tools" / "fuzz.sh"
ARTIFACTS = ROOT / "build" / "fuzz" / "artifacts"


def test_committed_corpus_is_small_whole_frames():
    seeds = sorted(CORPUS.iterdir())
    assert 12 <= len(seeds) <= 100
    assert sum(p.stat().st_size for p in seeds) < 100_000
    ids = set()
    for p in seeds:
        data = p.read_bytes()
        frames = make_corpus.split_frames(data)
        assert frames and sum(map(len, frames)) == len(data), f"{p.name} is not whole MAVLink 2 frames"
        ids.update(make_corpus.msgid(f) for f in frames)
    # the rig's message types: HEARTBEAT, PARAM_SET, HIL_RESET, HIL_RANGES, HIL_SENSOR_FRAME
    assert {0, 23}.issubset(ids) and len(ids) >= 5


def test_split_frames_skips_junk_and_keeps_signed_frames():
    plain = bytes([0xFD, 2, 0, 0, 7, 255, 190, 0, 0, 0, 0xAA, 0xBB, 0x01, 0x02])
    signed = bytes([0xFD, 1, 0x01, 0, 8, 255, 190, 23, 0, 0, 0x55, 0x10, 0x20]) + bytes(range(13))
    frames = make_corpus.split_frames(b"\x00\x13" + plain + b"\x99" + signed + plain[:5])
    assert frames == [plain, signed]
    assert make_corpus.msgid(signed) == 23


def test_make_corpus_names_a_missing_recording(tmp_path, capsys):
    assert make_corpus.main([str(tmp_path / "nope.mcap"), str(tmp_path / "out")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_fuzzer_runs_clean_for_the_configured_time():
    if shutil.which("clang++") is None:
        pytest.fail("clang++ is missing: apt-get install -y --no-install-recommends clang libclang-rt-14-dev")
    seconds = os.environ.get("HIL_FUZZ_SECONDS", "60")
    proc = subprocess.run([str(FUZZ_SH), seconds], cwd=ROOT, capture_output=True, text=True)
    tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-40:])
    assert proc.returncode == 0, f"tools/fuzz.sh {seconds} failed:\n{tail}"
    assert not any(ARTIFACTS.iterdir()), f"fuzzer left findings in {ARTIFACTS}:\n{tail}"
    assert "Done" in proc.stderr and "no findings" in proc.stdout
