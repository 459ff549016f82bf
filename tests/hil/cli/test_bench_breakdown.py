"""hil.bench.breakdown: the parts of a short recorded session (sim, host, pins), and one exchange with the bridge
per control period."""

from __future__ import annotations

import json
import re

from hil.bench import breakdown


def _run(capsys, seconds: float):
    assert breakdown.main(["--duration", str(seconds)]) == 0
    out = capsys.readouterr().out
    runs, periods = re.search(r"exchanges with the bridge: (\d+) for (\d+) control periods", out).groups()
    return out, int(runs), int(periods)


def test_breakdown_names_the_parts_and_counts_one_exchange_a_period(capsys):
    out, runs_short, periods_short = _run(capsys, 0.5)
    for part in ("bridge executing AVR", "pipe wait and hand-off", "packing and parsing: parse", "plant",
                 "writer thread: recording", "loop and rest"):
        assert part in out
    _, runs_long, periods_long = _run(capsys, 1.0)
    assert (periods_short, periods_long) == (50, 100)
    assert runs_long - runs_short == 50            # the handshake's exchanges alike, then one a period


def _json(capsys, *args):
    code = breakdown.main(["--duration", "0.5", "--json", *args])
    return code, json.loads(capsys.readouterr().out)


def test_breakdown_of_a_host_session_reads_the_host_builds_cpu(capsys):
    code, fig = _json(capsys, "--target", "host")
    assert code == 0 and fig["ok"] and fig["target"] == "host"
    parts = fig["parts_s"]
    assert "host build executing (its CPU)" in parts and "bridge executing AVR (bridge CPU)" not in parts
    assert fig["periods"] == 50                          # (exit 0: the host process's CPU was read)
    assert fig["link_calls"] >= fig["periods"]             # at least one pty exchange a period
    assert len(fig["load_average"]) == 3


def test_breakdown_of_a_pins_session_times_the_pin_signals(capsys):
    code, fig = _json(capsys, "--io", "pins", "--no-record")
    assert code == 0 and fig["ok"] and fig["io"] == "pins" and not fig["record"]
    assert fig["parts_s"]["pin signals (pins mode)"] > 0
    assert not any(k.startswith("writer thread: recording") for k in fig["parts_s"])


def test_breakdown_with_pymavlink_codec_runs_the_same_session(capsys):
    code, fig = _json(capsys, "--codec", "pymavlink", "--no-record")
    assert code == 0 and fig["ok"] and fig["codec"] == "pymavlink" and fig["periods"] == 50
    from hil import protocol
    assert protocol.hot_codec(True) is not None           # the option's patch is undone after the run


def test_breakdown_refuses_pins_on_host(capsys):
    assert breakdown.main(["--duration", "0.5", "--io", "pins", "--target", "host"]) == 2
    assert "--io pins runs only on --target sim" in capsys.readouterr().err
