"""Figures a session reports, and the table people read at the end.

Pure functions over what the session collected, so ``hil check`` and
``hil bench`` compute the same figures from a recording.
"""

from __future__ import annotations

import math

from .timing import percentile, timing_figures  # noqa: F401  (timing_figures: the one function, hil/timing.py)


def unwrap_u16(samples) -> int:
    """Total count from a series of wrapping uint16 counters (first sample = its own value)."""
    total, last = 0, 0
    for v in samples:
        total += (v - last) % 65536
        last = v
    return total


MIN_RATE_S = 1e-3


def link_figures(tx, rx, telemetry, duration_s: float, baud: int, sim: bool) -> dict:
    """Bytes per second and utilisation each way, frames and errors on each side."""
    bits = 11 if sim else 10      # simavr always adds a parity bit to the UART frame
    dur = duration_s if duration_s >= MIN_RATE_S else None   # no rate over less than a millisecond: null
    fw = dict(telemetry.totals) if hasattr(telemetry, "totals") else {
        name: unwrap_u16(getattr(m, name) for m in telemetry)
        for name in ("frames_ok", "crc_errors", "rejected", "seq_gaps", "overruns", "link_losses")}
    out = {
        "frames_tx": tx.frames, "frames_rx": rx.frames,
        "bytes_tx": tx.bytes, "bytes_rx": rx.bytes,
        "bytes_per_s_tx": tx.bytes / dur if dur else None, "bytes_per_s_rx": rx.bytes / dur if dur else None,
        "link_utilization_tx": tx.bytes * bits / dur / baud if dur else None,
        "link_utilization_rx": rx.bytes * bits / dur / baud if dur else None,
        "rig_crc_errors": rx.crc_errors, "rig_rejected": rx.rejected, "rig_seq_gaps": rx.seq_gaps,
        "fw_frames_ok": fw["frames_ok"], "fw_crc_errors": fw["crc_errors"], "fw_rejected": fw["rejected"],
        "fw_seq_gaps": fw["seq_gaps"], "fw_overruns": fw["overruns"], "fw_link_losses": fw["link_losses"],
        "baud": baud,
    }
    out["crc_errors"] = out["rig_crc_errors"] + out["fw_crc_errors"]
    out["seq_gaps"] = out["rig_seq_gaps"] + out["fw_seq_gaps"]
    out["link_utilization"] = max(out["link_utilization_tx"], out["link_utilization_rx"]) if dur else None
    return out


def telemetry_freshness(telemetry, end_s: float, steps: int, telem_div: int, before: int = 0) -> dict:
    """How current the firmware's own counters (fw_*, stack) are: they are the last HIL_TELEMETRY received.

    ``fw_counters_time_s``: the sensor-frame time that telemetry answered (None when none came);
    ``fw_counters_age_s``: how long before the end of the session; received against expected (the first
    ``before`` messages, which came before the control loop, not counted).
    """
    received = max(0, len(telemetry) - before)
    last = telemetry[-1] if received else None
    at = last.time_us / 1e6 if last is not None else None
    return {"fw_counters_time_s": at, "fw_counters_age_s": (end_s - at) if at is not None else None,
            "fw_telemetry_received": received, "fw_telemetry_expected": steps // max(1, telem_div)}




def _percent(v) -> str:
    return _fmt(None if v is None else 100 * v)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
            return f"{v:.3e}"
        return f"{v:.4g}"
    return str(v)


def format_table(rows: list[tuple[str, object, str]], title: str = "") -> str:
    """A two-column table (name, value with unit) rendered by rich, as plain text for any stream."""
    import io

    from rich import box
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title or None, title_justify="left", box=box.SIMPLE_HEAD, show_header=False,
                  pad_edge=False)
    table.add_column(no_wrap=True)
    table.add_column(overflow="fold")
    for name, value, unit in rows:
        table.add_row(name, f"{_fmt(value)}{(' ' + unit) if unit else ''}")
    out = io.StringIO()
    Console(file=out, width=200, color_system=None, highlight=False, emoji=False, markup=False).print(table)
    return "\n".join(line.rstrip() for line in out.getvalue().splitlines()).strip("\n")


def session_rows(flat: dict) -> list[tuple[str, object, str]]:
    """The summary table of ``hil run``, in reading order."""
    f = flat
    return [
        ("target / board", f"{f.get('target')} / {f.get('board')} fw {f.get('firmware_version')}", ""),
        ("scenario / controller", f"{f.get('scenario')} / {f.get('controller')}", ""),
        ("plant profile", f.get("profile", "paper"), ""),
        ("simulated time", f.get("sim_s"), "s"),
        ("wall time", f.get("wall_s"), "s"),
        ("real-time factor", f.get("rtf"), "x"),
        ("rms position error", f.get("rms_position_error_m"), "m"),
        ("max position error", f.get("max_position_error_m"), "m"),
        ("final position error", f.get("final_position_error_m"), "m"),
        ("rms heading error", f.get("rms_heading_error_deg"), "deg"),
        ("rms estimated error (fw est - desired)", f.get("rms_est_error_m"), "m"),
        ("rms odometry error (fw est - true)", f.get("rms_odometry_error_m"), "m"),
        ("energy (sum tau^2 dt)", f.get("energy_tau2"), "N^2 m^2 s"),
        ("boundary contacts", f.get("boundary_contacts"), ""),
        ("link rig->fw", f"{_fmt(f.get('bytes_per_s_tx'))} B/s, {_percent(f.get('link_utilization_tx'))} %", ""),
        ("link fw->rig", f"{_fmt(f.get('bytes_per_s_rx'))} B/s, {_percent(f.get('link_utilization_rx'))} %", ""),
        ("frames tx / rx", f"{f.get('frames_tx')} / {f.get('frames_rx')}", ""),
        ("firmware counters (fw)", _freshness(f), ""),
        ("CRC errors fw / rig", f"{f.get('fw_crc_errors')} / {f.get('rig_crc_errors')}", ""),
        ("rejected fw / rig", f"{f.get('fw_rejected')} / {f.get('rig_rejected')}", ""),
        ("seq gaps fw / rig", f"{f.get('fw_seq_gaps')} / {f.get('rig_seq_gaps')}", ""),
        ("step cycles min/med/p99/max" + (" (ns)" if f.get("cycle_hz") == 1_000_000_000 else ""),
         " / ".join(_fmt(f.get(k)) for k in ("step_cycles_min", "step_cycles_median", "step_cycles_p99",
                                               "step_cycles_max")), ""),
        ("loop cycles median / max", f"{_fmt(f.get('loop_cycles_median'))} / {_fmt(f.get('loop_cycles_max'))}", ""),
        ("cycles per period", f.get("cycles_per_period"), ""),
        ("deadline misses", f.get("deadline_misses"), ""),
        ("latency median / p99", f"{_fmt(f.get('latency_ms_median'))} / {_fmt(f.get('latency_ms_p99'))}", "ms"),
        ("stack high-water", f.get("stack_high_water_bytes"), "B"),
        ("link losses / overruns", f"{f.get('fw_link_losses')} / {f.get('fw_overruns')}", ""),
        ("fw vs float64 torque max err", f.get("ref_torque_max_abs_err"), "N m"),
        ("recording", f.get("record"), ""),
        *verdict_rows(f.get("verdict") or {}),
    ]


def _freshness(f: dict) -> str:
    """Where the fw figures come from: the last HIL_TELEMETRY received, when, and how many came."""
    got, want = f.get("fw_telemetry_received"), f.get("fw_telemetry_expected")
    if f.get("fw_counters_time_s") is None:
        return f"none received (0 of {want} HIL_TELEMETRY): fw figures are not known"
    return (f"as of the last HIL_TELEMETRY received, t={_fmt(f['fw_counters_time_s'])} s, "
            f"{_fmt(f['fw_counters_age_s'])} s before the end ({got} of {want} received)")


def verdict_rows(verdict: dict) -> list[tuple[str, object, str]]:
    """The verdict: pass or FAIL, then each criterion's measured value against its limit."""
    if not verdict:
        return []
    rows: list[tuple[str, object, str]] = [("verdict", "pass" if verdict.get("passed") else "FAIL", "")]
    for c in verdict.get("criteria", ()):
        if c["passed"] is None:
            text = f"not judged ({c['note']})"
        else:
            text = (f"{_fmt(c['measured'])} (limit {c['op']} {_fmt(c['limit'])}) "
                    f"{'ok' if c['passed'] else 'FAILED'}")
        rows.append((f"  {c['name']}", text, ""))
    return rows
