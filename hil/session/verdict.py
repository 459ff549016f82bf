"""The session verdict: a session passes only when the control loop demonstrably closed.

One place decides it (``judge``), from what the session measured; ``hil run`` exits 1
with the first failed criterion's line, and the summary and ``--json`` carry every
criterion with its measured value and limit. A session that is expected to degrade
(fault injection) relaxes the criteria explicitly with the ``hil run`` flags.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..errors import ConfigError
from plant.wire import HilStatus

# The HIL_ACTUATOR status bits the verdict judges: a bit the firmware raises says the loop ran degraded.
STATUS_BITS = dict(sensor_fault=int(HilStatus.SENSOR_FAULT), link_loss=int(HilStatus.LINK_LOSS),
                   saturated=int(HilStatus.SATURATED), duty_saturated=int(HilStatus.DUTY_SATURATED),
                   boundary=int(HilStatus.BOUNDARY))
STATUS_LIMITS = dict(sensor_fault=0.0, link_loss=None, saturated=0.5, duty_saturated=0.5, boundary=1.0)


def count_status(statuses) -> dict:
    """{bit name: steps whose HIL_ACTUATOR.status had it} over a session's replies."""
    out = dict.fromkeys(STATUS_BITS, 0)
    for st in statuses:
        if st:
            for name, bit in STATUS_BITS.items():
                if st & bit:
                    out[name] += 1
    return out


@dataclass
class VerdictCriteria:
    """When a session passes. Defaults (documented in README and ``hil run --help``):

    at least 10 control steps; at least 95 % of the sensor frames answered by their own
    HIL_ACTUATOR (link-loss replies do not count); RMS position error at most 0.10 m and
    the largest at most 0.30 m; in real time at most 5 % of the steps missing their
    deadline; on the AVR the longest firmware step within one control period.
    """

    min_steps: int = 10
    min_reply_fraction: float = 0.95
    # most steps the firmware may flag with each status bit, as a fraction (--max-status-fraction NAME=F);
    # link_loss None: the complement of min_reply_fraction (a session allowed to lose frames may see it)
    max_status_fraction: dict = field(default_factory=lambda: dict(STATUS_LIMITS))
    max_rms_position_error_m: float = 0.10
    max_position_error_m: float = 0.30
    max_deadline_miss_fraction: float = 0.05      # judged in real time only
    max_step_period_fraction: float = 1.0         # judged on the AVR only (its cycles are the budget)

    def validate(self) -> None:
        """Reject limits that cannot be met or are not numbers, naming the flag to fix."""
        if not isinstance(self.min_steps, int) or isinstance(self.min_steps, bool) or self.min_steps < 1:
            raise ConfigError(f"--min-steps {self.min_steps!r} must be a whole number >= 1",
                              "give e.g. --min-steps 10")
        for name, flag in (("min_reply_fraction", "--min-reply-fraction"),
                           ("max_deadline_miss_fraction", "--max-deadline-miss-fraction")):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ConfigError(f"{flag} {v!r} is not a fraction", f"give a number in [0, 1], e.g. {flag} 0.9")
        for name, v in self.max_status_fraction.items():
            if name not in STATUS_BITS:
                raise ConfigError(f"--max-status-fraction {name}: no such status bit",
                                  f"use one of {', '.join(STATUS_BITS)}")
            if v is not None and not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ConfigError(f"--max-status-fraction {name}={v!r} is not a fraction",
                                  f"give a number in [0, 1], e.g. --max-status-fraction {name}=0.1")
        for name, flag in (("max_rms_position_error_m", "--max-rms-error"),
                           ("max_position_error_m", "--max-position-error"),
                           ("max_step_period_fraction", "--max-step-period-fraction")):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise ConfigError(f"{flag} {v!r} must be a positive finite number", f"give e.g. {flag} 0.5")


@dataclass
class Criterion:
    """One judged criterion: measured value against its limit; passed None when not applicable."""

    name: str
    flag: str
    measured: float | int | None
    limit: float | int
    op: str                      # ">=" or "<="
    passed: bool | None
    note: str = ""

    def line(self) -> str:
        """One line naming the criterion, what was measured and the flag that sets its limit."""
        m = "none" if self.measured is None else _num(self.measured)
        if self.passed is None:
            return f"{self.name}: not judged ({self.note})"
        rel = ("<" if self.op == ">=" else ">") if not self.passed else self.op
        note = f"{self.note}; " if self.note else ""
        sets = f"{self.flag} sets the limit" if self.flag else "no flag relaxes it"
        return f"{self.name} {m} {rel} {_num(self.limit)} ({note}{sets})"


@dataclass
class Verdict:
    """Every criterion of one session; passed only when none failed."""

    criteria: list[Criterion] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed is not False for c in self.criteria)

    @property
    def failed(self) -> list[Criterion]:
        return [c for c in self.criteria if c.passed is False]

    def reason(self) -> str | None:
        """The line ``hil run`` prints when the session failed (None when it passed)."""
        bad = self.failed
        if not bad:
            return None
        more = f" (and {len(bad) - 1} more: {', '.join(c.name for c in bad[1:])})" if len(bad) > 1 else ""
        return f"session failed: {bad[0].line()}{more}"

    def to_json(self) -> dict:
        return {"passed": self.passed, "failed": [c.name for c in self.failed],
                "criteria": [asdict(c) for c in self.criteria]}


def _num(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _finite(v) -> bool:
    """A real, finite number (not None, NaN or inf): the only kind a criterion can pass on."""
    try:
        return v is not None and not isinstance(v, bool) and math.isfinite(v)
    except TypeError:
        return False


def _le(measured, limit) -> bool:
    """measured <= limit, false for a missing, NaN or infinite figure (fail closed)."""
    return _finite(measured) and measured <= limit


def _ge(measured, limit) -> bool:
    """measured >= limit, false for a missing, NaN or infinite figure (fail closed)."""
    return _finite(measured) and measured >= limit


def status_criteria(c: VerdictCriteria, steps: int, counts: dict | None) -> list[Criterion]:
    """One criterion per judged status bit: the fraction of steps the firmware flagged with it, its count
    named (a sensor fault on 500 of 600 steps fails the session even when the tracking held)."""
    if counts is None:
        return []
    out = []
    for name, limit in c.max_status_fraction.items():
        if limit is None:
            limit = round(1.0 - c.min_reply_fraction, 12) if name == "link_loss" else 1.0
        n = int(counts.get(name, 0))
        frac = n / steps if steps else 0.0
        out.append(Criterion(f"{name}_fraction", f"--max-status-fraction {name}=F", frac, limit, "<=",
                             frac <= limit, f"{n} of {steps} steps flagged HIL_STATUS_{name.upper()} by the firmware"))
    return out


def judge(c: VerdictCriteria, *, steps: int, answered: int, misses: int, rms_m: float | None,
          max_m: float | None, realtime: bool, board: str | None, step_cycles_max: float | None,
          cycles_per_period: float | None, status_counts: dict | None = None,
          nonfinite: tuple[int, str | None] = (0, None)) -> Verdict:
    """The verdict of a session from its figures (the one place it is decided).

    ``nonfinite``: (count, where the first came from) of the NaN or inf torques the firmware
    replied or the float64 twin computed: any one fails the session, whatever the flags."""
    frac = answered / steps if steps else 0.0
    n_bad, first_bad = nonfinite
    out = [
        Criterion("nonfinite_torques", "", n_bad, 0, "<=", n_bad == 0,
                  f"first: {first_bad}" if n_bad else "every torque a finite number"),
        Criterion("steps", "--min-steps", steps, c.min_steps, ">=", _ge(steps, c.min_steps)),
        Criterion("reply_fraction", "--min-reply-fraction", frac, c.min_reply_fraction, ">=",
                  steps > 0 and _ge(frac, c.min_reply_fraction), f"{answered} of {steps} frames answered"),
        *status_criteria(c, steps, status_counts),
        Criterion("rms_position_error_m", "--max-rms-error", rms_m, c.max_rms_position_error_m, "<=",
                  _le(rms_m, c.max_rms_position_error_m)),
        Criterion("max_position_error_m", "--max-position-error", max_m, c.max_position_error_m, "<=",
                  _le(max_m, c.max_position_error_m)),
    ]
    miss_frac = misses / steps if steps else None
    if realtime:
        out.append(Criterion("deadline_miss_fraction", "--max-deadline-miss-fraction", miss_frac,
                             c.max_deadline_miss_fraction, "<=", _le(miss_frac, c.max_deadline_miss_fraction),
                             f"{misses} of {steps} steps late"))
    else:
        out.append(Criterion("deadline_miss_fraction", "--max-deadline-miss-fraction", miss_frac,
                             c.max_deadline_miss_fraction, "<=", None,
                             "lockstep: the schedule waits for the firmware"))
    if board == "avr":
        frac_p = (step_cycles_max / cycles_per_period) if step_cycles_max is not None and cycles_per_period else None
        if frac_p is not None and not _finite(cycles_per_period):
            frac_p = math.nan                 # x / inf is 0: a budget that could not be measured must not pass
        out.append(Criterion("step_period_fraction", "--max-step-period-fraction", frac_p,
                             c.max_step_period_fraction, "<=", _le(frac_p, c.max_step_period_fraction),
                             "longest firmware step over the control period" if frac_p is not None
                             else "no firmware step was measured"))
    else:
        out.append(Criterion("step_period_fraction", "--max-step-period-fraction", None,
                             c.max_step_period_fraction, "<=", None,
                             f"board {board or 'unknown'}: its step time is not the AVR's cycle budget"))
    return Verdict(out)
