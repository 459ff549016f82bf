"""libFuzzer run of the firmware's frame parser and handlers (tools/fuzz.sh), and its seed corpus.

tools/fuzz.sh fuzzes two builds, unsigned (no key) and signed (the harness signs with the build's
throw-away key), and prints the edges covered per handler. HIL_FUZZ_SECONDS sets the run length
per variant (default 30, what CI runs: a minute in all); the long run is tools/fuzz.sh 1800.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "fuzz"))
import make_corpus  # noqa: E402

CORPUS = ROOT / "firmware" / "fuzz" / "corpus"
FUZZ_SH = ROOT / "tools" / "fuzz.sh"
ARTIFACTS = [ROOT / "build" / "fuzz" / "artifacts", ROOT / "build" / "fuzz-signed" / "artifacts"]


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
    assert ids <= {m.id for m in _dialect_messages()}, "seeds with ids the dialect does not have: remake them"
    # PARAM_SET and HIL_RESET signed too (from a signed session): seeds for the signed variant
    signed = {make_corpus.msgid(f) for p in seeds for f in make_corpus.split_frames(p.read_bytes()) if f[2] & 1}
    assert signed == {23, _dialect_id("HIL_RESET")}


def _dialect_messages():
    from hil import dialect

    mod = dialect.load()
    return [cls for cls in mod.mavlink_map.values()]


def _dialect_id(name: str) -> int:
    return next(cls.id for cls in _dialect_messages() if cls.msgname == name)


def test_split_frames_skips_junk_and_keeps_signed_frames():
    plain = bytes([0xFD, 2, 0, 0, 7, 255, 190, 0, 0, 0, 0xAA, 0xBB, 0x01, 0x02])
    signed = bytes([0xFD, 1, 0x01, 0, 8, 255, 190, 23, 0, 0, 0x55, 0x10, 0x20]) + bytes(range(13))
    frames = make_corpus.split_frames(b"\x00\x13" + plain + b"\x99" + signed + plain[:5])
    assert frames == [plain, signed]
    assert make_corpus.msgid(signed) == 23


def test_make_corpus_names_a_missing_recording(tmp_path, capsys):
    assert make_corpus.main([str(tmp_path / "nope.mcap"), str(tmp_path / "out")]) == 2
    assert "no such recording" in capsys.readouterr().err


def _handler_edges(out: str) -> dict[str, dict[str, int]]:
    """{variant: {handler: covered edges}} from tools/fuzz.sh's coverage tables."""
    tables: dict[str, dict[str, int]] = {}
    variant = None
    for line in out.splitlines():
        m = re.match(r"tools/fuzz\.sh: (\w+) variant, edges covered per handler", line)
        if m:
            variant = tables.setdefault(m.group(1), {})
            continue
        m = re.match(r"\s+(\w+)\s+(\d+)/(\d+)\s+\d+$", line)
        if m and variant is not None:
            variant[m.group(1)] = int(m.group(2))
    return tables


@pytest.mark.slow          # 50-90 s (measured at load 15); make test-all runs it
def test_fuzzer_runs_clean_and_reaches_the_param_and_reset_handlers():
    if shutil.which("clang++") is None:
        pytest.fail("clang++ is missing: apt-get install -y --no-install-recommends clang libclang-rt-14-dev")
    seconds = os.environ.get("HIL_FUZZ_SECONDS", "30")
    proc = subprocess.run([str(FUZZ_SH), seconds], cwd=ROOT, capture_output=True, text=True, timeout=600)
    tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-60:])
    assert proc.returncode == 0, f"tools/fuzz.sh {seconds} failed:\n{tail}"
    for folder in ARTIFACTS:
        assert not any(folder.iterdir()), f"fuzzer left findings in {folder}:\n{tail}"
    assert proc.stderr.count("Done") == 2 and "no findings, handlers reached" in proc.stdout
    edges = _handler_edges(proc.stdout)
    assert set(edges) == {"unsigned", "signed"}, tail
    for variant, handlers in edges.items():
        for name in ("on_param_set", "on_reset", "on_sensor_frame", "on_message"):
            assert handlers.get(name, 0) > 0, f"{variant} variant: {name} not reached:\n{tail}"
    assert edges["signed"]["signing_check"] > edges["unsigned"]["signing_check"]   # the hash path runs
