"""The one place the tests' waits scale: HIL_TEST_WAIT_SCALE (default 1) multiplies every safety-net
wait of the helpers (a reply, a child process, a board coming up) on a machine slower or busier than
usual. A wait is a bound against a hang, never a speed requirement: scaling it changes how long a
broken test takes to fail, not whether a working one passes."""
from __future__ import annotations

import math
import os


def wait_scale() -> float:
    """HIL_TEST_WAIT_SCALE as a positive finite number (1 when unset); anything else is an error, not 1."""
    text = os.environ.get("HIL_TEST_WAIT_SCALE", "").strip()
    if not text:
        return 1.0
    try:
        scale = float(text)
    except ValueError:
        scale = math.nan
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"HIL_TEST_WAIT_SCALE={text!r} is not a positive number; give e.g. HIL_TEST_WAIT_SCALE=3")
    return scale


def wait_s(seconds: float) -> float:
    """A safety-net wait of ``seconds`` on a quiet machine, scaled by HIL_TEST_WAIT_SCALE."""
    return seconds * wait_scale()
