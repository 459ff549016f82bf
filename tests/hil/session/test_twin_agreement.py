"""The live float64 twin (hil.session.twin): its steps are check's reference, bit for bit, and its running
agreement with the firmware's replies is exact (values computed here by hand, not by the code under test).

Fast (no session: a golden recording's rig bytes are fed in): ``make mutate`` runs these against each
mutant of twin.py.
"""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from hil.record import open_recording
from hil.replay import cut_records, iter_reference, read_tx_records
from hil.session.twin import Agreement, LiveReference

GOLDEN = Path(__file__).resolve().parents[3] / "recordings" / "golden" / "rect-ah2.mcap"


def reply(t, torque):
    return SimpleNamespace(time_us=t, torque=list(torque))


@pytest.fixture(scope="module")
def records():
    return cut_records(read_tx_records(open_recording(GOLDEN)), 0.5)


def test_live_reference_gives_check_s_reference_write_by_write(records):
    want = [(msgs, steps) for _, msgs, steps in iter_reference(records)]
    live = LiveReference()
    got = [live.feed(r) for r in records]
    assert len(got) == len(records) and sum(len(s) for _, s in got) >= 40
    assert [s for _, s in got] == [s for _, s in want]
    assert [[m.get_type() for m in msgs] for msgs, _ in got] == [[m.get_type() for m in msgs] for msgs, _ in want]
    assert live.notes == [] and live.board is None
    assert LiveReference({}).board == {}


def test_agreement_is_the_largest_wheel_difference_and_its_rms():
    a = Agreement()
    a.expect({"time_us": 10, "torque": [1.0, 1.0, 1.0, 1.0]})
    a.add(reply(10, [1.0, 1.25, 0.5, 1.0]))                  # wheel differences 0, .25, .5, 0: 0.5
    a.add(reply(20, [0.0, 0.0, 0.0, 0.125]))                 # the reply first (pins mode), then its step
    a.expect({"time_us": 20, "torque": [0.0, 0.0, 0.0, 0.0]})
    a.expect({"time_us": 30, "torque": [2.0, 2.0, 2.0, 2.0]})
    a.add(reply(30, [2.0, 2.0, 2.0, 2.0]))                   # 0
    f = a.figures()
    assert f["ref_steps_compared"] == 3 == a.n
    assert f["ref_torque_max_abs_err"] == 0.5
    assert f["ref_torque_rms_err"] == math.sqrt((0.25 + 0.125 ** 2 + 0.0) / 3)
    assert f["ref_torque_nonfinite"] == 0 and f["ref_torque_first_nonfinite"] is None
    assert a.nonfinite == 0 and a.nonfinite_twin == 0       # what the session verdict reads
    assert a.sum_sq == 0.25 + 0.015625


def test_the_largest_difference_is_kept_whatever_the_order():
    a = Agreement()
    for t, d in enumerate((0.25, 0.75, 0.5)):
        a.expect({"time_us": t, "torque": [0.0, 0.0, 0.0, 0.0]})
        a.add(reply(t, [0.0, -d, 0.0, 0.0]))                 # negative: the difference is absolute
    assert a.figures()["ref_torque_max_abs_err"] == 0.75 and a.max_abs == 0.75


def test_no_comparison_gives_zero_figures():
    f = Agreement().figures()
    assert f == {"ref_torque_max_abs_err": 0.0, "ref_torque_rms_err": 0.0, "ref_steps_compared": 0,
                 "ref_torque_nonfinite": 0, "ref_torque_first_nonfinite": None}


def test_unmatched_steps_and_replies_are_kept_up_to_keep_then_the_oldest_go():
    assert Agreement.KEEP == 256
    a = Agreement()
    for t in range(300):
        a.expect({"time_us": t, "torque": [0.0] * 4})
    assert len(a._torque) == 256 and min(a._torque) == 300 - 256
    a.add(reply(0, [9.0] * 4))                     # its step was dropped: waits as a reply, compares nothing
    assert a.n == 0 and 0 in a._replies
    a.add(reply(299, [0.5] * 4))
    assert a.n == 1 and a.max_abs == 0.5 and 299 not in a._torque
    b = Agreement()
    for t in range(257):
        b.add(reply(t, [0.0] * 4))
    assert len(b._replies) == 256 and 0 not in b._replies and 256 in b._replies
    b.expect({"time_us": 256, "torque": [0.25] * 4})
    assert b.n == 1 and b.max_abs == 0.25 and 256 not in b._replies
    b.expect({"time_us": 0, "torque": [0.25] * 4})  # its reply was dropped: the step waits
    assert b.n == 1 and 0 in b._torque


def test_a_time_us_given_as_float_or_string_matches_its_integer():
    a = Agreement()
    a.expect({"time_us": "40", "torque": [0.0] * 4})
    a.add(reply(40.0, [0.0, 0.0, 0.0, 0.25]))
    assert a.n == 1 and a.max_abs == 0.25


def test_only_the_first_nonfinite_is_named_and_each_is_counted_by_side():
    a = Agreement()
    a.expect({"time_us": 1, "torque": [0.0, 0.0, 0.0, math.inf]})
    a.add(reply(1, [0.0] * 4))
    a.expect({"time_us": 2, "torque": [0.0] * 4})
    a.add(reply(2, [math.nan, 0.0, 0.0, 0.0]))
    a.expect({"time_us": 3, "torque": [0.0] * 4})
    a.add(reply(3, [0.5, 0.0, 0.0, 0.0]))
    f = a.figures()
    assert (f["ref_torque_nonfinite"], a.nonfinite_twin, a.n) == (2, 1, 3)
    assert f["ref_torque_first_nonfinite"] == "float64 twin torque RR = inf for the frame at time_us=1"
    assert f["ref_torque_max_abs_err"] is None and f["ref_torque_rms_err"] is None
    assert a.max_abs == 0.5 and a.sum_sq == 0.25            # the finite comparison still counted


def test_a_wheel_beyond_the_four_is_named_by_its_index():
    a = Agreement()
    a.expect({"time_us": 1, "torque": [0.0] * 5})
    a.add(reply(1, [0.0, 0.0, 0.0, 0.0, math.nan]))
    assert a.figures()["ref_torque_first_nonfinite"] == "firmware's HIL_ACTUATOR torque 4 = nan for the frame at time_us=1"


def test_any_wheel_index_past_the_four_is_named_by_number():
    a = Agreement()
    a.expect({"time_us": 1, "torque": [0.0] * 6})
    a.add(reply(1, [0.0] * 5 + [math.inf]))
    assert a.figures()["ref_torque_first_nonfinite"] == "firmware's HIL_ACTUATOR torque 5 = inf for the frame at time_us=1"


def test_one_nonfinite_comparison_is_enough_to_void_the_error_figures():
    a = Agreement()
    a.expect({"time_us": 1, "torque": [0.0] * 4})
    a.add(reply(1, [0.0, 0.0, math.nan, 0.0]))
    f = a.figures()
    assert f["ref_torque_nonfinite"] == 1
    assert f["ref_torque_max_abs_err"] is None and f["ref_torque_rms_err"] is None


def test_a_reply_without_wheels_compares_as_no_difference():
    a = Agreement()
    a.expect({"time_us": 1, "torque": []})
    a.add(reply(1, []))
    assert a.n == 1 and a.max_abs == 0.0 and a.sum_sq == 0.0
    assert a.figures()["ref_torque_rms_err"] == 0.0
