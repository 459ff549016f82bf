"""Figures of one recording: numerics against the reference, timing, resources, tracking.

Pure functions over a RunData; the checks compare them with tolerances and a baseline."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..elf import avr_sizes
from ..summary import percentile
from .loading import RunData, meta_number, rate_hz
from .tolerances import Tolerances


def float32_ordinal(values) -> np.ndarray:
    """Map float32 values onto integers so that adjacent floats differ by 1 (-0 and +0 both 0)."""
    bits = np.asarray(values, dtype=np.float32).view(np.int32).astype(np.int64)
    return np.where(bits < 0, -(bits & 0x7FFFFFFF), bits)


def ulp_distance(firmware, reference) -> np.ndarray:
    """Distance in float32 ULPs between firmware values and the reference rounded to float32."""
    return np.abs(float32_ordinal(firmware) - float32_ordinal(np.asarray(reference, dtype=np.float64)))


def signal_errors(t_s, firmware, reference, rel_floor: float, window: float) -> dict:
    """Error figures of one signal: max abs/rel, ULP percentiles, growth first vs last window."""
    fw = np.asarray(firmware, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    n = len(fw)
    if n == 0:
        return {"n": 0}
    err = np.abs(fw - ref)
    mag = np.abs(ref)
    big = mag >= rel_floor
    ulp = ulp_distance(fw, ref).ravel()
    per_sample = err.max(axis=1) if err.ndim > 1 else err
    k = max(1, int(math.ceil(window * n)))
    first, last = float(per_sample[:k].mean()), float(per_sample[-k:].mean())
    t = np.asarray(t_s, dtype=np.float64)
    if not np.all(np.isfinite(per_sample)):
        slope = float("nan")            # a NaN in the firmware's output: every figure of it says so
    else:
        slope = float(np.polyfit(t, per_sample, 1)[0]) if n >= 3 and np.ptp(t) > 0 else 0.0
    return {
        "n": int(n),
        "max_abs": float(err.max()),
        "rms_abs": float(np.sqrt(np.mean(err ** 2))),
        "max_rel": float((err[big] / mag[big]).max()) if big.any() else 0.0,
        "ulp_p50": percentile(ulp.tolist(), 50), "ulp_p90": percentile(ulp.tolist(), 90),
        "ulp_p99": percentile(ulp.tolist(), 99), "ulp_max": float(ulp.max()),
        "first_window_abs": first, "last_window_abs": last, "slope_abs_per_s": slope,
    }


def numerics_figures(run: RunData, tol: Tolerances) -> dict:
    """Per signal: firmware against the reference step with the same time_us."""
    by_time = {}
    for step in run.reference:
        by_time.setdefault(int(step["time_us"]), step)
    window = float(tol.data["numerics"].get("growth_window", 0.1))
    out = {}
    pairs = {"torque": (run.actuators, "torque")}
    for sig in ("lambda_hat", "est_pos", "est_vel"):
        pairs[sig] = (run.telemetry, sig)
    for sig, (series, key) in pairs.items():
        t, fw, ref = [], [], []
        for m in series:
            r = by_time.get(int(m["time_us"]))
            if r is None:
                continue
            t.append(m["time_us"] / 1e6)
            fw.append(m[key])
            ref.append(r[key])
        out[sig] = signal_errors(t, fw, ref, float(tol.signal(sig).get("rel_floor", 0.0)), window)
    return out


# HIL_STATUS bits the float64 reference computes (plant/reference/pipeline.py); the others (LINK_LOSS, OVERRUN,
# SENSOR_FAULT) come from the board and the link, which the reference does not model
REFERENCE_STATUS_BITS = ("ACTIVE", "BOUNDARY", "SATURATED", "RANGES_STALE", "DUTY_SATURATED")


def discrete_figures(run: RunData) -> dict:
    """Duties and HIL_STATUS bits of each step against the reference step with the same time_us.

    duty: the largest count difference, how many wheel duties are off by one (float32 and float64 on
    either side of a rounding boundary), and how many the firmware zeroes where the reference drives or
    drives where the reference is 0 (a dead band of another width); status: per bit the reference
    computes, the steps where firmware and reference disagree (and the first of them)."""
    from plant.wire import HilStatus

    by_time = {}
    for step in run.reference:
        by_time.setdefault(int(step["time_us"]), step)
    n = worst = off1 = dead = nonzero = 0
    dead_at = None
    bits = {name: int(HilStatus[name]) for name in REFERENCE_STATUS_BITS}
    status = {name: {"mismatches": 0, "first_at_s": None, "firmware_set": 0, "reference_set": 0} for name in bits}
    steps = 0
    for a in run.actuators:
        r = by_time.get(int(a["time_us"]))
        if r is None:
            continue
        steps += 1
        for f, g in zip(a.get("duty") or (), r.get("duty") or ()):
            n += 1
            d = abs(int(f) - int(g))
            worst = max(worst, d)
            off1 += d == 1
            nonzero += g != 0
            if (f == 0) != (g == 0):
                dead += 1
                dead_at = a["time_us"] / 1e6 if dead_at is None else dead_at
        for name, bit in bits.items():
            fw, ref = bool(a["status"] & bit), bool(int(r["status"]) & bit)
            st = status[name]
            st["firmware_set"] += fw
            st["reference_set"] += ref
            if fw != ref:
                st["mismatches"] += 1
                if st["first_at_s"] is None:
                    st["first_at_s"] = a["time_us"] / 1e6
    return {"duty": {"n": n, "nonzero_in_reference": nonzero, "max_abs_counts": worst if n else None,
                     "off_by_one": off1, "off_by_one_fraction": off1 / n if n else None,
                     "dead_band_mismatches": dead, "dead_band_first_at_s": dead_at},
            "status": status, "steps": steps}


def timing_figures(run: RunData) -> dict:
    """Step and loop cycles of a recording (hil.timing.timing_figures, the session summary's function)."""
    from ..timing import timing_figures as figures_of

    fw = run.firmware or {}
    board = fw.get("board") or ("host" if (run.replay.get("target") or run.session.get("target")) == "host" else "avr")
    return {**figures_of(run.actuators, run.telemetry, 0, rate_hz(run)),
            "io": run.session.get("io") or run.replay.get("io") or "serial", "board": board,
            "clock_hz": meta_number(fw, "hil.firmware", "cycle_hz", float, None, minimum=1)}


def timing_deltas(run: RunData, base: RunData) -> dict:
    """Step by step against the baseline: step cycles per HIL_ACTUATOR, loop cycles per HIL_TELEMETRY."""
    from ..timing import step_deltas

    return {"step_cycles": step_deltas(run.actuators, base.actuators, "step_cycles"),
            "loop_cycles": step_deltas(run.telemetry, base.telemetry, "loop_cycles"),
            "per_stage": None}


def _stats(values) -> dict:
    vals = list(values)
    if not vals:
        return {"n": 0, "median": None, "p99": None, "max": None}
    return {"n": len(vals), "median": percentile(vals, 50), "p99": percentile(vals, 99), "max": float(max(vals))}


def measured_figures(run: RunData) -> dict:
    """The rig's own timing figures (hil.check.measured) and the firmware's self-report held against them.

    ``latency``: wire latency per step; ``unaccounted``: wire latency less the step_cycles the firmware
    reported for that step (what the parser and the reply's start take; grows when the report lies);
    ``reported_over_wire_max``: the most a reported step exceeds the wire latency that contains it (<= 0
    for an honest build); ``awake``: awake cycles per period, per kind of period; ``loop_over_awake_max``:
    the most a reported HIL_TELEMETRY.loop_cycles exceeds the awake cycles of its period and the next (a
    loop may run into the next period)."""
    m = run.measured or {"available": False, "why": "not measured"}
    target = run.replay.get("target") or run.session.get("target") or ""
    out: dict[str, Any] = {"available": bool(m.get("available")), "why": m.get("why"), "target": target,
                           "sim": target == "sim"}
    if not m.get("available"):
        return out
    lat = {x["time_us"]: x["latency_cycles"] for x in m["latency"]}
    step = {int(a["time_us"]): a["step_cycles"] for a in run.actuators}
    both = [t for t in lat if t in step]
    out["latency"] = _stats(lat.values())
    out["unaccounted"] = _stats(lat[t] - step[t] for t in both)
    over = [(step[t] - lat[t], t) for t in both]
    worst = max(over) if over else None
    out["reported_over_wire_max"] = None if worst is None else float(worst[0])
    out["reported_over_wire_at_s"] = None if worst is None else worst[1] / 1e6
    out["steps_matched"] = len(both)
    kinds: dict[str, list[int]] = {}
    for p in m["periods"]:
        kinds.setdefault(p["kind"], []).append(p["awake_cycles"])
    out["awake"] = {k: _stats(v) for k, v in sorted(kinds.items())}
    # a loop iteration starts in its frame's period and may run into the next one when the next frame comes
    # early (a real-time rig catching up): held to the awake cycles of both
    ps = m["periods"]
    awake = {a["time_us"]: a["awake_cycles"] + b["awake_cycles"] for a, b in zip(ps, ps[1:])}
    loops = [(int(t["loop_cycles"]) - awake[int(t["time_us"])], int(t["time_us"])) for t in run.telemetry
             if int(t["time_us"]) in awake]
    out["loop_over_awake_max"] = float(max(loops)[0]) if loops else None
    out["periods_without_counters"] = m.get("periods_without_counters", 0)
    return out


def elf_sizes(elf: Path) -> dict:
    """Flash and static SRAM of an AVR ELF (hil.elf.avr_sizes), naming the file."""
    return {**avr_sizes(elf), "elf": str(elf)}


def _file_sha(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def resource_figures(run: RunData, elf: Path | None) -> dict:
    """Flash and static SRAM (from the ELF or the recording's metadata), stack high-water (telemetry)."""
    out: dict[str, Any] = {"flash_bytes": None, "sram_static_bytes": None, "elf": None, "sizes_from": None}
    if elf is not None:
        out.update(elf_sizes(elf), sizes_from="--firmware ELF")
    else:
        for name, meta in (("hil.golden", run.golden), ("hil.replay", run.replay)):
            if meta.get("flash_bytes"):
                out.update(flash_bytes=meta_number(meta, name, "flash_bytes", int, minimum=0),
                           sram_static_bytes=meta_number(meta, name, "sram_static_bytes", int, minimum=0),
                           elf=meta.get("firmware_file"), sizes_from=f"metadata {name}")
                break
        else:
            fw = run.session.get("firmware_file", "")
            if fw and fw.endswith(".elf") and Path(fw).exists() and _file_sha(Path(fw)) == run.session.get(
                    "firmware_sha256"):
                out.update(elf_sizes(Path(fw)), sizes_from="the recording's firmware_file")
    stack = [m.get("stack_high_water", 0) for m in run.telemetry]
    out["stack_high_water_bytes"] = max(stack) if stack else None
    return out


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def tracking_figures(run: RunData) -> dict:
    """Position and heading error of /plant/truth against the desired pose in the frame of the same instant."""
    if not run.truth or not run.frames:
        return {"available": False}
    ref = {int(f["time_us"]): f["desired_pos"] for f in run.frames}
    e2, th2, emax, n, final = 0.0, 0.0, 0.0, 0, None
    for tr in run.truth:
        pr = ref.get(int(round(tr["t"] * 1e6)))
        if pr is None:
            continue
        x, y, th = tr["pose"]
        e = math.hypot(x - pr[0], y - pr[1])
        dth = _wrap_pi(th - pr[2])
        e2 += e * e
        th2 += dth * dth
        emax = max(emax, e)
        n += 1
        final = e
    if n == 0:
        return {"available": False}
    return {"available": True, "samples": n, "rms_position_error_m": math.sqrt(e2 / n),
            "max_position_error_m": emax, "final_position_error_m": final,
            "rms_heading_error_deg": math.degrees(math.sqrt(th2 / n))}


def figures(run: RunData, tol: Tolerances, elf: Path | None = None) -> dict:
    """All figures of one recording."""
    return {"numerics": numerics_figures(run, tol), "discrete": discrete_figures(run),
            "coverage": coverage_figures(run), "timing": timing_figures(run), "measured": measured_figures(run),
            "resources": resource_figures(run, elf), "tracking": tracking_figures(run),
            "run": {"scenario": run.session.get("scenario") or _nested(run.replay, "scenario"),
                    "controller": run.session.get("controller") or _nested(run.replay, "controller"),
                    "truncated": run.truncated, "damage": run.damage,
                    "actuators": len(run.actuators), "telemetry": len(run.telemetry),
                    "reference_steps": len(run.reference), "realtime": is_realtime(run),
                    "link_losses": {"episodes": len(run.losses or {}),
                                    "loss_replies": sum((run.losses or {}).values()),
                                    "resumed_at_s": [t / 1e6 for t in sorted(run.losses or {})]}}}


def coverage_figures(run: RunData) -> dict:
    """Which PIPELINE.md branches the reference took on this input (whole file, plant.reference COVERAGE_BRANCHES):
    per branch the steps that took it, and the branches never taken."""
    from plant.reference.pipeline import COVERAGE_BRANCHES

    from ..replay import reference_params

    counts = dict(run.coverage or {})
    return {"counts": {b: counts.get(b, 0) for b in COVERAGE_BRANCHES},
            "never": [b for b in COVERAGE_BRANCHES if not counts.get(b)],
            "max_wall_innovation_m": counts["wall.max_innovation_um"] / 1e6 if "wall.max_innovation_um" in counts
            else None, "wall_gate_m": _session_param(run, "WALL_GATE", reference_params({}).extra["WALL_GATE"])}


def _session_param(run: RunData, name: str, default: float) -> float:
    """A parameter the recording's session set (its metadata's params, NAME=VALUE;...), else ``default``."""
    for kv in (run.session.get("params") or "").split(";"):
        key, _, value = kv.partition("=")
        if key == name:
            try:
                return float(value)
            except ValueError:
                break
    return float(default)


def is_realtime(run: RunData) -> bool:
    """Whether the recording ran on a real-time clock (a board, the virtual Mega, RFC 2217, --realtime), not in
    lockstep (simavr or the host build on frame time, and every replay)."""
    if run.replay.get("target"):
        return False
    target = run.session.get("target") or ""
    return target not in ("sim", "host") or run.session.get("realtime") not in (None, "", "None", "False")


def _nested(replay_meta: dict, key: str):
    import json

    try:
        return json.loads(replay_meta.get("source_session", "{}")).get(key)
    except ValueError:
        return None
