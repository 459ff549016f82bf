"""The session verdict's one decision (hil.session.verdict), criterion by criterion, at each boundary.

Fast (no session): these are the tests ``make mutate`` runs against each mutant of verdict.py, so every
limit, comparison, default and line of text is pinned by a value computed here, not by the code under test.
"""
from __future__ import annotations

import math

import pytest

from hil.errors import ConfigError
from hil.session.verdict import Criterion, Verdict, VerdictCriteria, judge

AVR_PERIOD = 160_000.0          # 16 MHz at 100 Hz


def figures(**kw):
    """A clean AVR lockstep session's figures: 100 steps, all answered, on the path, steps well in budget."""
    args = dict(steps=100, answered=100, misses=0, rms_m=0.01, max_m=0.02, realtime=False, board="avr",
                step_cycles_max=16_000.0, cycles_per_period=AVR_PERIOD)
    args.update(kw)
    return args


def verdict(criteria=None, **kw) -> Verdict:
    return judge(criteria or VerdictCriteria(), **figures(**kw))


def by_name(v: Verdict) -> dict:
    return {c.name: c for c in v.criteria}


def test_the_documented_defaults():
    c = VerdictCriteria()
    assert (c.min_steps, c.min_reply_fraction, c.max_rms_position_error_m, c.max_position_error_m,
            c.max_deadline_miss_fraction, c.max_step_period_fraction) == (10, 0.95, 0.10, 0.30, 0.05, 1.0)
    c.validate()


def test_a_clean_session_passes_and_every_criterion_is_listed_in_order():
    v = verdict()
    assert v.passed and v.failed == [] and v.reason() is None
    assert [c.name for c in v.criteria] == ["nonfinite_torques", "steps", "reply_fraction", "rms_position_error_m",
                                            "max_position_error_m", "deadline_miss_fraction", "step_period_fraction"]
    c = by_name(v)
    assert c["steps"].measured == 100 and c["steps"].limit == 10 and c["steps"].op == ">="
    assert c["reply_fraction"].measured == 1.0 and c["reply_fraction"].note == "100 of 100 frames answered"
    assert c["step_period_fraction"].measured == 0.1 and c["step_period_fraction"].passed is True
    assert c["nonfinite_torques"].measured == 0 and c["nonfinite_torques"].passed is True
    assert c["nonfinite_torques"].note == "every torque a finite number"


@pytest.mark.parametrize("steps, ok", [(9, False), (10, True), (11, True)])
def test_steps_at_the_limit_pass(steps, ok):
    v = verdict(steps=steps, answered=steps)
    assert by_name(v)["steps"].passed is ok and v.passed is ok


def test_zero_steps_fail_steps_and_reply_fraction():
    v = verdict(steps=0, answered=0)
    c = by_name(v)
    assert c["steps"].passed is False and c["reply_fraction"].passed is False and c["reply_fraction"].measured == 0.0
    assert c["deadline_miss_fraction"].measured is None
    # with min_steps 1 and no reply needed the zero-step session still fails on its replies (steps > 0)
    loose = verdict(VerdictCriteria(min_steps=1, min_reply_fraction=0.0), steps=0, answered=0)
    assert [x.name for x in loose.failed] == ["steps", "reply_fraction"]


@pytest.mark.parametrize("answered, ok", [(94, False), (95, True), (96, True)])
def test_reply_fraction_at_the_limit_passes(answered, ok):
    c = by_name(verdict(answered=answered))["reply_fraction"]
    assert c.passed is ok and c.measured == answered / 100 and c.limit == 0.95


@pytest.mark.parametrize("name, key, limit", [("rms_position_error_m", "rms_m", 0.10),
                                              ("max_position_error_m", "max_m", 0.30)])
def test_position_errors_at_the_limit_pass_and_above_fail(name, key, limit):
    assert by_name(verdict(**{key: limit}))[name].passed is True
    above = verdict(**{key: limit * 1.001})
    assert by_name(above)[name].passed is False and above.failed[0].name == name
    assert by_name(verdict(**{key: None}))[name].passed is False         # not measured: fails closed
    assert by_name(verdict(**{key: 0.0}))[name].passed is True


def test_deadline_misses_are_judged_only_in_real_time():
    lock = by_name(verdict(misses=100))["deadline_miss_fraction"]
    assert lock.passed is None and lock.note == "lockstep: the schedule waits for the firmware"
    assert lock.measured == 1.0
    for misses, ok in ((4, True), (5, True), (6, False)):
        c = by_name(verdict(realtime=True, misses=misses))["deadline_miss_fraction"]
        assert c.passed is ok and c.measured == misses / 100 and c.note == f"{misses} of 100 steps late"
    assert by_name(verdict(realtime=True, steps=0, answered=0))["deadline_miss_fraction"].passed is False


def test_the_step_budget_is_judged_on_the_avr_only():
    for cycles, ok in ((AVR_PERIOD, True), (AVR_PERIOD + 1, False), (0.0, True)):
        c = by_name(verdict(step_cycles_max=cycles))["step_period_fraction"]
        assert c.passed is ok and c.measured == cycles / AVR_PERIOD
        assert c.note == "longest firmware step over the control period"
    none = by_name(verdict(step_cycles_max=None))["step_period_fraction"]
    assert none.passed is False and none.measured is None and none.note == "no firmware step was measured"
    zero = by_name(verdict(cycles_per_period=0.0))["step_period_fraction"]
    assert zero.passed is False and zero.measured is None
    for board in ("host", None):
        c = by_name(verdict(board=board, step_cycles_max=1e12))["step_period_fraction"]
        assert c.passed is None and c.measured is None
        assert c.note == f"board {board or 'unknown'}: its step time is not the AVR's cycle budget"
    relaxed = by_name(verdict(VerdictCriteria(max_step_period_fraction=2.0), step_cycles_max=AVR_PERIOD * 2))
    assert relaxed["step_period_fraction"].passed is True


def test_nonfinite_torques_fail_with_their_count_and_origin():
    v = verdict(nonfinite=(1, "the float64 twin"))
    c = by_name(v)["nonfinite_torques"]
    assert c.passed is False and c.measured == 1 and c.limit == 0 and c.note == "first: the float64 twin"
    assert v.failed == [c] and v.reason() == ("session failed: nonfinite_torques 1 > 0 (first: the float64 twin; "
                                              "no flag relaxes it)")


def test_lines_name_measured_value_relation_and_flag():
    up = Criterion("steps", "--min-steps", 3, 10, ">=", False)
    assert up.line() == "steps 3 < 10 (--min-steps sets the limit)"
    down = Criterion("rms", "--max-rms-error", 0.123456, 0.1, "<=", False, "a note")
    assert down.line() == "rms 0.1235 > 0.1 (a note; --max-rms-error sets the limit)"
    ok = Criterion("rms", "--max-rms-error", 0.05, 0.1, "<=", True)
    assert ok.line() == "rms 0.05 <= 0.1 (--max-rms-error sets the limit)"
    ok_up = Criterion("steps", "--min-steps", 30, 10, ">=", True)
    assert ok_up.line() == "steps 30 >= 10 (--min-steps sets the limit)"
    missing = Criterion("rms", "--max-rms-error", None, 0.1, "<=", False)
    assert missing.line() == "rms none > 0.1 (--max-rms-error sets the limit)"
    skipped = Criterion("deadline", "--max-deadline-miss-fraction", 0.5, 0.05, "<=", None, "lockstep")
    assert skipped.line() == "deadline: not judged (lockstep)"


def test_the_reason_names_the_first_failure_and_counts_the_rest():
    v = verdict(steps=5, answered=1, rms_m=1.0, max_m=1.0)
    assert [c.name for c in v.failed] == ["steps", "reply_fraction", "rms_position_error_m", "max_position_error_m"]
    assert v.reason() == ("session failed: steps 5 < 10 (--min-steps sets the limit) (and 3 more: reply_fraction, "
                          "rms_position_error_m, max_position_error_m)")
    one = verdict(rms_m=0.2)
    assert one.reason() == "session failed: rms_position_error_m 0.2 > 0.1 (--max-rms-error sets the limit)"
    js = v.to_json()
    assert js["passed"] is False and js["failed"] == [c.name for c in v.failed]
    assert js["criteria"][1] == {"name": "steps", "flag": "--min-steps", "measured": 5, "limit": 10, "op": ">=",
                                 "passed": False, "note": ""}
    assert verdict().to_json()["passed"] is True and verdict().to_json()["failed"] == []


def test_not_judged_criteria_do_not_fail_a_verdict():
    v = Verdict([Criterion("a", "-a", None, 1, "<=", None), Criterion("b", "-b", 1, 1, "<=", True)])
    assert v.passed and v.failed == [] and v.reason() is None
    assert not Verdict([Criterion("a", "-a", 2, 1, "<=", False)]).passed


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "10", None])
def test_min_steps_must_be_a_whole_number_from_one(bad):
    with pytest.raises(ConfigError, match=r"--min-steps .* must be a whole number >= 1"):
        VerdictCriteria(min_steps=bad).validate()


@pytest.mark.parametrize("field, flag", [("min_reply_fraction", "--min-reply-fraction"),
                                         ("max_deadline_miss_fraction", "--max-deadline-miss-fraction")])
def test_fractions_must_lie_in_zero_one(field, flag):
    for good in (0.0, 1.0, 0, 1, 0.5):
        VerdictCriteria(**{field: good}).validate()
    for bad in (-0.01, 1.01, math.nan, "0.5", None):
        with pytest.raises(ConfigError, match=f"{flag} .* is not a fraction"):
            VerdictCriteria(**{field: bad}).validate()


@pytest.mark.parametrize("field, flag", [("max_rms_position_error_m", "--max-rms-error"),
                                         ("max_position_error_m", "--max-position-error"),
                                         ("max_step_period_fraction", "--max-step-period-fraction")])
def test_limits_must_be_positive_and_finite(field, flag):
    for good in (1e-9, 1, 5.0):
        VerdictCriteria(**{field: good}).validate()
    for bad in (0, 0.0, -1.0, math.nan, math.inf, "1", None):
        with pytest.raises(ConfigError, match=f"{flag} .* must be a positive finite number"):
            VerdictCriteria(**{field: bad}).validate()
    VerdictCriteria(min_steps=1).validate()


def test_measured_values_of_other_types_fail_closed():
    assert by_name(verdict(rms_m="0.01"))["rms_position_error_m"].passed is False
    assert by_name(verdict(rms_m=True))["rms_position_error_m"].passed is False
    assert by_name(verdict(max_m=-math.inf))["max_position_error_m"].passed is False


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_nonfinite_figures_fail_closed(bad):
    for key, name in (("rms_m", "rms_position_error_m"), ("max_m", "max_position_error_m"),
                      ("step_cycles_max", "step_period_fraction")):
        assert by_name(verdict(**{key: bad}))[name].passed is False
    assert by_name(verdict(cycles_per_period=bad))["step_period_fraction"].passed is False
    assert by_name(verdict(realtime=True, misses=bad))["deadline_miss_fraction"].passed is False
    assert by_name(verdict(steps=100, answered=bad))["reply_fraction"].passed is False


def test_two_failures_name_the_second_as_one_more():
    v = verdict(rms_m=0.2, max_m=0.5)
    assert v.reason() == ("session failed: rms_position_error_m 0.2 > 0.1 (--max-rms-error sets the limit) "
                          "(and 1 more: max_position_error_m)")


def test_the_board_name_is_compared_by_value_as_decoded_from_the_wire():
    decoded = "".join(["a", "v", "r"])          # a string built at run time, as the handshake's is: not interned
    c = by_name(verdict(board=decoded, step_cycles_max=AVR_PERIOD * 2))["step_period_fraction"]
    assert c.passed is False and c.measured == 2.0


def test_a_single_step_session_can_pass_with_min_steps_one():
    v = verdict(VerdictCriteria(min_steps=1), steps=1, answered=1)
    assert v.passed and by_name(v)["reply_fraction"].measured == 1.0


def test_judge_takes_its_figures_by_name_only():
    with pytest.raises(TypeError):
        judge(VerdictCriteria(), 100, 100, 0, 0.01, 0.02, False, "avr", 16_000.0, AVR_PERIOD)  # noqa
