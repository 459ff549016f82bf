"""The session verdict: a real session passes only when the loop closed (issue 13 item 2).

Each failing case is a whole session (the AVR build under simavr, or the host build);
``hil run`` exits 1 with one line naming the criterion, and --json carries every
criterion's measured value.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hil.errors import LinkTimeout
from hil.session import Session, SessionConfig
from hil.session import VerdictCriteria

from conftest import ROOT


def session(**kw):
    kw.setdefault("target", "sim")
    kw.setdefault("duration_s", 1.0)
    kw.setdefault("profile", "paper")
    kw.setdefault("scenario", "rect")
    return Session(SessionConfig(**kw)).run()


def hil_run(*args):
    return subprocess.run([sys.executable, "-m", "hil", "run", "--profile", "paper", "--quiet", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def criterion(verdict: dict, name: str) -> dict:
    return next(c for c in verdict["criteria"] if c["name"] == name)


def test_a_clean_session_passes_with_every_criterion_measured(avr_elf):
    res = session(duration_s=1.0)
    assert res.ok and res.failure is None and res.verdict["passed"]
    assert criterion(res.verdict, "steps")["measured"] == 100
    assert criterion(res.verdict, "reply_fraction")["measured"] == 1.0
    assert 0 < criterion(res.verdict, "step_period_fraction")["measured"] < 1
    assert criterion(res.verdict, "deadline_miss_fraction")["passed"] is None      # lockstep: not judged


def test_no_replies_fails_and_names_the_reply_fraction(avr_elf):
    done = hil_run("--target", "sim", "--duration", "1", "--fault", "drop=1", "--json")
    err = done.stderr.strip().splitlines()
    assert done.returncode == 1, done.stderr
    assert len(err) == 1 and "reply_fraction 0 < 0.95" in err[0] and "--min-reply-fraction" in err[0]
    flat = json.loads(done.stdout)
    assert flat["ok"] is False and "reply_fraction" in flat["verdict"]["failed"]
    assert criterion(flat["verdict"], "reply_fraction")["measured"] == 0.0


def test_zero_steps_fails(avr_elf):
    done = hil_run("--target", "sim", "--duration", "1e-300")
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]
    assert "steps 0 < 10" in done.stderr


def test_a_robot_far_off_its_path_fails_on_rms_and_on_max(avr_elf):
    # a wrong encoder resolution: the firmware believes it moves a tenth of what it does
    res = session(duration_s=3.0, params={"ENC_CPR": 13200.0})
    assert not res.ok
    assert res.verdict["failed"][0] == "rms_position_error_m" and "max_position_error_m" in res.verdict["failed"]
    assert res.failure.startswith("session failed: rms_position_error_m")
    relaxed = session(duration_s=3.0, params={"ENC_CPR": 13200.0},
                      verdict=VerdictCriteria(max_rms_position_error_m=1e3))
    assert relaxed.verdict["failed"] == ["max_position_error_m"]


def test_a_degraded_faulted_session_passes_only_with_relaxed_criteria(avr_elf):
    args = ["--target", "sim", "--duration", "2", "--fault", "drop=0.2@0.5s"]
    strict = hil_run(*args)
    assert strict.returncode == 1 and "reply_fraction" in strict.stderr
    relaxed = hil_run(*args, "--min-reply-fraction", "0.5")
    assert relaxed.returncode == 0, relaxed.stderr


def test_realtime_deadline_misses_fail(host_binary):
    # every reply 15 ms late at 100 Hz: each one misses its deadline
    res = session(target="host", realtime=True, duration_s=0.5, faults=["delay=15ms"],
                  verdict=VerdictCriteria(min_reply_fraction=0.0))
    c = criterion(res.verdict, "deadline_miss_fraction")
    assert c["passed"] is False and c["measured"] > 0.9
    assert "deadline_miss_fraction" in res.verdict["failed"]


def test_realtime_timeout_applies_to_missing_replies(host_binary):
    # no sensor frame reaches the firmware: --timeout ends the session instead of running 3 s unanswered
    with pytest.raises(LinkTimeout, match="0.5 s of wall time"):
        session(target="host", realtime=True, duration_s=3.0, timeout_s=0.5, faults=["drop=1"])


def test_bad_verdict_limits_are_config_errors():
    from hil.errors import ConfigError

    for bad in (VerdictCriteria(min_steps=0), VerdictCriteria(min_reply_fraction=1.5),
                VerdictCriteria(max_rms_position_error_m=float("nan"))):
        with pytest.raises(ConfigError):
            bad.validate()


# the three limits no test used to pass to hil run (a mutant ignoring them survived): each flag moves its limit

def test_min_steps_flag_sets_the_limit(avr_elf):
    over = hil_run("--target", "sim", "--duration", "1", "--min-steps", "101", "--json")
    assert over.returncode == 1 and "steps 100 < 101 (--min-steps sets the limit)" in over.stderr
    assert criterion(json.loads(over.stdout)["verdict"], "steps")["limit"] == 101
    at = hil_run("--target", "sim", "--duration", "1", "--min-steps", "100", "--json")
    assert at.returncode == 0, at.stderr
    assert criterion(json.loads(at.stdout)["verdict"], "steps")["limit"] == 100


def test_max_step_period_fraction_flag_sets_the_limit(avr_elf):
    base = hil_run("--target", "sim", "--duration", "1", "--json")
    assert base.returncode == 0, base.stderr
    measured = criterion(json.loads(base.stdout)["verdict"], "step_period_fraction")["measured"]
    assert 0 < measured < 1                                  # the AVR's longest step within its period
    below = f"{measured / 2:.6g}"
    tight = hil_run("--target", "sim", "--duration", "1", "--max-step-period-fraction", below, "--json")
    assert tight.returncode == 1 and "step_period_fraction" in tight.stderr
    assert f"> {float(below):.4g} (longest firmware step over the control period; --max-step-period-fraction" \
        in tight.stderr
    c = criterion(json.loads(tight.stdout)["verdict"], "step_period_fraction")
    assert c["limit"] == float(below) and c["measured"] == measured and c["passed"] is False


def test_max_deadline_miss_fraction_flag_sets_the_limit(host_binary):
    # every reply 15 ms late at 100 Hz: all steps miss; the flag alone decides whether that fails
    args = ["--target", "host", "--realtime", "--duration", "0.5", "--fault", "delay=15ms",
            "--min-reply-fraction", "0", "--max-rms-error", "1000", "--max-position-error", "1000", "--json"]
    strict = hil_run(*args, "--max-deadline-miss-fraction", "0.5")
    assert strict.returncode == 1 and "deadline_miss_fraction" in strict.stderr, strict.stderr
    c = criterion(json.loads(strict.stdout)["verdict"], "deadline_miss_fraction")
    assert c["limit"] == 0.5 and c["measured"] > 0.9 and c["passed"] is False
    loose = hil_run(*args, "--max-deadline-miss-fraction", "1")
    assert loose.returncode == 0, loose.stderr
    c = criterion(json.loads(loose.stdout)["verdict"], "deadline_miss_fraction")
    assert c["limit"] == 1.0 and c["passed"] is True
