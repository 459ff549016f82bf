"""The firmware's timing figures: one function for the session summary and for ``hil check``.

Both read the same two series (HIL_ACTUATOR.step_cycles per step, HIL_TELEMETRY.loop_cycles
per telemetry), the session as live objects, check as decoded dicts from a recording: so a
figure in a session summary and the same figure in a check report are computed alike.
"""

from __future__ import annotations

import math
from collections import Counter

CYCLE_SERIES = ("step_cycles", "loop_cycles")
CYCLE_STATS = ("median", "p99", "max")


def percentile(values, q: float) -> float:
    """Nearest-rank percentile (q in 0..100) of a non-empty sequence; nan if empty."""
    vals = sorted(values)
    if not vals:
        return float("nan")
    rank = max(1, math.ceil(q / 100.0 * len(vals)))
    return float(vals[rank - 1])


def counter_percentile(counts: Counter, q: float) -> float:
    """Nearest-rank percentile (q in 0..100) of the values a Counter holds with their counts; nan if empty."""
    n = sum(counts.values())
    if n == 0:
        return float("nan")
    rank, seen = max(1, math.ceil(q / 100.0 * n)), 0
    for value in sorted(counts):
        seen += counts[value]
        if seen >= rank:
            return float(value)
    return float(max(counts))


def _get(item, name):
    """A field of a decoded message (dict) or of a live object, None if absent."""
    if isinstance(item, dict):
        return item.get(name)
    return getattr(item, name, None)


def timing_figures(steps, telemetry, cycle_hz: int = 0, rate_hz: float = 100.0) -> dict:
    """Step and loop cycles (min/median/p99/max), deadline misses, round-trip latency, stack.

    ``steps``: objects or dicts with ``step_cycles`` (and, live, ``sent_ns``, ``reply_ns``,
    ``deadline_miss``); ``telemetry``: with ``loop_cycles`` and ``stack_high_water``. Figures a
    recording cannot give (latency and jitter without send times) are None. A session's StepLog brings
    its own figures over every step (it keeps only the last steps as records)."""
    if hasattr(steps, "figures"):
        return _with_telemetry(steps.figures(), telemetry, cycle_hz, rate_hz)
    cycles = [c for c in (_get(s, "step_cycles") for s in steps) if c is not None]
    loops = [c for c in (_get(m, "loop_cycles") for m in telemetry) if c]
    lat = [(_get(s, "reply_ns") - _get(s, "sent_ns")) / 1e6 for s in steps
           if _get(s, "reply_ns") is not None and _get(s, "sent_ns") is not None]
    sent = [_get(s, "sent_ns") for s in steps if _get(s, "sent_ns") is not None]
    intervals = [(b - a) / 1e6 for a, b in zip(sent, sent[1:])]
    mean_iv = sum(intervals) / len(intervals) if intervals else 0.0
    jitter = math.sqrt(sum((v - mean_iv) ** 2 for v in intervals) / len(intervals)) if intervals else 0.0
    stack = max((_get(m, "stack_high_water") or 0 for m in telemetry), default=0)
    out = {"steps": len(steps), "rate_hz": rate_hz,
           "step_cycles_min": min(cycles) if cycles else None}
    for name, vals in (("step_cycles", cycles), ("loop_cycles", loops)):
        out[f"{name}_median"] = percentile(vals, 50) if vals else None
        out[f"{name}_p99"] = percentile(vals, 99) if vals else None
        out[f"{name}_max"] = max(vals) if vals else None
    out.update({
        "cycle_hz": cycle_hz,
        "cycles_per_period": cycle_hz / rate_hz if cycle_hz else None,
        "deadline_misses": sum(1 for s in steps if _get(s, "deadline_miss")),
        "latency_ms_median": percentile(lat, 50) if lat else None,
        "latency_ms_p99": percentile(lat, 99) if lat else None,
        "latency_ms_max": max(lat) if lat else None,
        "period_jitter_ms": jitter,
        "stack_high_water_bytes": stack,
    })
    return out


def _with_telemetry(out: dict, telemetry, cycle_hz: int, rate_hz: float) -> dict:
    """A StepLog's figures completed with the telemetry's loop cycles and stack, in timing_figures' order."""
    loops = telemetry.loop_cycles if hasattr(telemetry, "loop_cycles") else \
        Counter(c for c in (_get(m, "loop_cycles") for m in telemetry) if c)
    full = {"steps": out["steps"], "rate_hz": rate_hz, "step_cycles_min": out["step_cycles_min"],
            "step_cycles_median": out["step_cycles_median"], "step_cycles_p99": out["step_cycles_p99"],
            "step_cycles_max": out["step_cycles_max"],
            "loop_cycles_median": counter_percentile(loops, 50) if loops else None,
            "loop_cycles_p99": counter_percentile(loops, 99) if loops else None,
            "loop_cycles_max": max(loops) if loops else None,
            "cycle_hz": cycle_hz, "cycles_per_period": cycle_hz / rate_hz if cycle_hz else None}
    full.update({k: out[k] for k in ("deadline_misses", "latency_ms_median", "latency_ms_p99", "latency_ms_max",
                                     "period_jitter_ms")})
    full["stack_high_water_bytes"] = getattr(telemetry, "stack_high_water", None) if hasattr(
        telemetry, "stack_high_water") else max((_get(m, "stack_high_water") or 0 for m in telemetry), default=0)
    return full


def step_deltas(steps, base_steps, key: str = "step_cycles") -> dict:
    """Step-by-step change of ``key`` against a baseline, steps matched by their frame time_us.

    Replaying the same bytes into the same build gives the same cycles, so any non-zero delta
    is the build's doing."""
    base = {}
    for m in base_steps:
        base.setdefault(int(_get(m, "time_us")), _get(m, key))
    deltas = []
    for m in steps:
        b = base.get(int(_get(m, "time_us")))
        v = _get(m, key)
        if b is not None and v is not None and (key != "loop_cycles" or (b and v)):
            deltas.append((int(v) - int(b), int(_get(m, "time_us"))))
    if not deltas:
        return {"matched": 0}
    worst = max(deltas)
    return {"matched": len(deltas), "slower": sum(1 for d, _ in deltas if d > 0),
            "faster": sum(1 for d, _ in deltas if d < 0), "largest_increase": worst[0],
            "largest_increase_at_s": worst[1] / 1e6, "smallest_change": min(deltas)[0]}
