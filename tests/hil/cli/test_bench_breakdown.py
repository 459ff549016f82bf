"""hil.bench.breakdown: the parts of a short recorded session, and one exchange with the bridge per control period."""

from __future__ import annotations

import re

from hil.bench import breakdown


def _run(capsys, seconds: float):
    assert breakdown.main(["--duration", str(seconds)]) == 0
    out = capsys.readouterr().out
    runs, periods = re.search(r"exchanges with the bridge: (\d+) for (\d+) control periods", out).groups()
    return out, int(runs), int(periods)


def test_breakdown_names_the_parts_and_counts_one_exchange_a_period(capsys):
    out, runs_short, periods_short = _run(capsys, 0.5)
    for part in ("bridge executing AVR", "pipe wait and hand-off", "pymavlink parse", "plant",
                 "writer thread: recording", "loop and rest"):
        assert part in out
    _, runs_long, periods_long = _run(capsys, 1.0)
    assert (periods_short, periods_long) == (50, 100)
    assert runs_long - runs_short == 50            # the handshake's exchanges alike, then one a period
