"""The heading sin/cos of the firmware (core/trig.h mh_sincos_heading, the generated quarter-wave table
read by core/trig_table.cpp) against sin/cos of the binary angle 2 pi lsb / 65536, for every int16 sample."""
from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers.firmware import build_firmware

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "firmware" / "core"
GEN = ROOT / "build" / "gen" / "c"
OUT = ROOT / "build" / "test_trig"

PROBE = r"""
#include <stdio.h>
#include "trig.h"
int main(void)
{
    for (long l = -32768; l <= 32767; ++l) {
        float s, c;
        mh_sincos_heading((int16_t)l, &s, &c);
        printf("%.9g %.9g\n", s, c);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def heading_sincos() -> np.ndarray:
    """(65536, 2) float32 sin, cos of every heading sample, from the firmware's code built for the host."""
    cxx = shutil.which("g++")
    assert cxx, "g++ is installed by tools/setup.sh"
    build_firmware()  # generates build/gen/c/sin_table_gen.h
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "probe.cpp").write_text(PROBE)
    exe = OUT / "probe"
    subprocess.run([cxx, "-O2", "-std=gnu++14", "-ffp-contract=off", "-fno-fast-math", "-I", str(CORE), "-I", str(GEN),
                    str(OUT / "probe.cpp"), str(CORE / "trig_table.cpp"), "-o", str(exe)], check=True, timeout=600)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True, timeout=600).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()], dtype=np.float32)


def test_heading_sincos_is_the_float32_rounding_of_the_exact_angle(heading_sincos):
    """Every sample: sin and cos are the float32 roundings of the exact values (0 ulp)."""
    lsb = np.arange(-32768, 32768)
    angle = 2.0 * np.pi * lsb / 65536.0
    exact = np.stack([np.sin(angle), np.cos(angle)], axis=1)
    exact[np.abs(exact) < 1e-15] = 0.0  # the zeros at whole quarter turns (float64's pi leaves 1e-16)
    exact = exact.astype(np.float32)
    bad = np.flatnonzero((heading_sincos != exact).any(axis=1))
    assert bad.size == 0, f"{bad.size} samples differ, first lsb {lsb[bad[0]]}: {heading_sincos[bad[0]]} vs {exact[bad[0]]}"


def test_heading_sincos_quadrant_edges(heading_sincos):
    """The quadrant comes from the top two bits: exact 0, +-1 at the quarter turns, and +-pi at -32768."""
    at = {lsb: heading_sincos[lsb + 32768] for lsb in (0, 16384, -16384, -32768)}
    assert tuple(at[0]) == (0.0, 1.0)
    assert at[16384][0] == 1.0 and at[16384][1] == 0.0
    assert at[-16384][0] == -1.0 and at[-16384][1] == 0.0
    assert at[-32768][0] == 0.0 and at[-32768][1] == -1.0
    one = heading_sincos[32768 + 1]
    assert one[0] == np.float32(math.sin(2 * math.pi / 65536)) and one[1] == np.float32(math.cos(2 * math.pi / 65536))
