"""The heading sin/cos of the firmware (core/trig.h, mh_sincos_heading with the knot table of
core/trig_table.h) against math.sin/cos of the exact angle lsb * 1e-4, for every int16 sample."""
from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "firmware" / "core"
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


def test_knot_table_entries_are_float32_of_sin_cos():
    text = (CORE / "trig_table.h").read_text()
    pairs = re.findall(r"\{([-0-9.e]+)f, ([-0-9.e]+)f\}, /\* (\d+) \*/", text)
    assert len(pairs) == 32
    for s, c, k in pairs:
        a = 256 * int(k) * 1e-4
        assert np.float32(float(s)) == np.float32(math.sin(a)), f"knot {k}: sin"
        assert np.float32(float(c)) == np.float32(math.cos(a)), f"knot {k}: cos"


@pytest.fixture(scope="module")
def heading_sincos() -> np.ndarray:
    """(65536, 2) float32 sin, cos of every heading sample, from the firmware's code built for the host."""
    cxx = shutil.which("g++")
    if cxx is None:
        pytest.skip("g++ not installed")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "probe.cpp").write_text(PROBE)
    exe = OUT / "probe"
    subprocess.run([cxx, "-O2", "-ffp-contract=off", "-fno-fast-math", "-I", str(CORE), str(OUT / "probe.cpp"),
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()], dtype=np.float32)


def test_heading_sincos_is_within_three_ulp_of_the_exact_angle(heading_sincos):
    lsb = np.arange(-32768, 32768)
    exact = np.stack([np.sin(lsb * 1e-4), np.cos(lsb * 1e-4)], axis=1)
    ulp = np.spacing(np.abs(exact).astype(np.float32)).astype(np.float64)
    err_ulp = np.abs(heading_sincos.astype(np.float64) - exact) / ulp
    assert err_ulp.max() < 3.0, f"worst {err_ulp.max():.2f} ulp at lsb {lsb[err_ulp.max(axis=1).argmax()]}"
    # absolute: better than the float32 rounding of the angle itself (up to 1.2e-7 rad near pi)
    assert np.abs(heading_sincos - exact).max() < 1.2e-7


def test_heading_sincos_keeps_small_angles_relative(heading_sincos):
    """Around 0 (knot 0) sin is the series of b itself: a heading of 1 LSB gives sin = 1e-4 to 1 ulp."""
    one = heading_sincos[32768 + 1]
    assert abs(float(one[0]) - math.sin(1e-4)) <= float(np.spacing(np.float32(1e-4)))
    assert one[1] == np.float32(math.cos(1e-4))
