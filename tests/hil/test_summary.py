"""The session summary's link figures: a rate over no link time cannot be measured, so it is null (printed '-'),
not a division by a tiny number (a 1e-300 s session used to print 1.3e+11 B/s, 2.9e+08 %)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from hil.summary import format_table, link_figures, session_rows


def _side(nbytes: int):
    return SimpleNamespace(frames=3, bytes=nbytes, crc_errors=0, rejected=0, seq_gaps=0)


def test_rates_over_a_second_of_link_time():
    f = link_figures(_side(5000), _side(2500), [], 1.0, 500000, sim=True)
    assert f["bytes_per_s_tx"] == 5000 and f["bytes_per_s_rx"] == 2500
    assert f["link_utilization_tx"] == pytest.approx(5000 * 11 / 500000)
    assert f["link_utilization"] == f["link_utilization_tx"]


@pytest.mark.parametrize("duration_s", [0.0, 1e-300, 1e-4])
def test_no_rate_over_no_link_time(duration_s):
    f = link_figures(_side(131), _side(206), [], duration_s, 500000, sim=True)
    assert f["bytes_tx"] == 131 and f["bytes_rx"] == 206          # the counts still stand
    for key in ("bytes_per_s_tx", "bytes_per_s_rx", "link_utilization_tx", "link_utilization_rx", "link_utilization"):
        assert f[key] is None, key
    text = format_table([r for r in session_rows(f) if r[0].startswith("link ")])
    assert "- B/s, - %" in text
