"""The link's bulk parse (core/link.cpp link_poll: a MAVLink 2 header, the payload, and the last payload byte
with the CRC each taken in one go) returns the same frames at the same byte, with the same message bytes,
counters and parser state, as the generated parser fed byte by byte, on random streams of good, spoilt,
MAVLink 1, signed-flagged and junk frames reaching it in random chunks (tests/firmware/programs/link_bulk_check.cpp,
built for the host)."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from helpers.firmware import build_firmware

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "firmware" / "core"
PROGRAM = ROOT / "tests" / "firmware" / "programs" / "link_bulk_check.cpp"
OUT = ROOT / "build" / "test_link_bulk"


def compile_check(link_cpp: Path, exe: Path) -> Path:
    cxx = shutil.which("g++")
    assert cxx, "g++ is installed by tools/setup.sh"
    build_firmware()  # the generated MAVLink C (build/gen/c) and the host's signing_key.h (no key)
    subprocess.run([cxx, "-O2", "-std=gnu++14", "-Wall", "-Wextra", "-Werror", "-Wno-address-of-packed-member",
                    f"-DLINK_CPP=\"{link_cpp}\"", "-I", str(CORE), "-I", str(ROOT / "build" / "gen" / "c"),
                    "-I", str(ROOT / "build" / "host"), str(PROGRAM), str(CORE / "signing.cpp"), "-o", str(exe)],
                   check=True, timeout=600)
    return exe


@pytest.fixture(scope="module")
def check_exe() -> Path:
    OUT.mkdir(parents=True, exist_ok=True)
    return compile_check(CORE / "link.cpp", OUT / "link_bulk_check")


def run(exe: Path, seed: int, frames: int) -> tuple[int, str]:
    proc = subprocess.run([str(exe), str(seed), str(frames)], capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout.strip()


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_bulk_parse_equals_the_byte_by_byte_parse(check_exe, seed):
    code, out = run(check_exe, seed, 20000)
    assert code == 0, out
    f = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", out)}
    # the stream exercised both good frames and the counters of bad ones
    assert f["frames_ok"] > 10000 and f["crc_errors"] > 1000 and f["rejected"] > 1000, out
    # and the bulk paths took nearly all of it (the rest: MAVLink 1, signed frames, junk, resync)
    assert f["bulk_bytes"] >= 0.9 * f["bytes"], out


def test_the_check_sees_a_wrong_bulk_parse(tmp_path):
    """A link.cpp whose bulk tail forgets the payload's zero-fill past a trimmed end: the check fails."""
    text = (CORE / "link.cpp").read_text()
    spoilt = text.replace("if (idx < fill_len) memset", "if (0) memset")
    assert spoilt != text
    (tmp_path / "link.cpp").write_text(spoilt)
    code, out = run(compile_check(tmp_path / "link.cpp", tmp_path / "check"), 1, 20000)
    assert code == 1 and out.startswith("FAIL") and "message buffer differs" in out, out
