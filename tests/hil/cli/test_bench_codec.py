"""hil.bench.codec: both codecs run on the same messages, agree, and the figure names them and the load."""

from __future__ import annotations

import json

from hil.bench import codec


def test_codec_bench_compares_both_codecs_on_agreeing_output(capsys):
    assert codec.main(["--frames", "50", "--rounds", "2", "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)
    for side in ("pymavlink_us", "fast_us"):
        assert fig[side]["pack"] > 0 and fig[side]["parse"] > 0
    assert len(fig["load_average_before"]) == 3 and fig["rounds"] == 2


def test_codec_bench_refuses_an_empty_run(capsys):
    assert codec.main(["--frames", "0"]) == 2
    assert "at least 1" in capsys.readouterr().err
