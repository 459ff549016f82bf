"""The benchmark table people read: value, target and verdict, how measured, and the baseline."""

from __future__ import annotations

import math
import os

from hil.bench.figures import HIGHER, Comparison, Figure
from hil.summary import _fmt

SECTIONS = (("speed", "Speed"), ("cycles", "Firmware cycles (ATmega2560, 16 MHz)"),
            ("budget", "Step budget per plant profile, and each stage's cycles"), ("memory", "Memory"),
            ("link", "Link and headroom"), ("robot", "Robot board (drivers on pins)"), ("recording", "Recording"),
            ("campaign", "Campaign throughput"), ("pins", "Pin-level emulation (--io pins beside --io serial)"))


def _target_text(f: Figure) -> str:
    if f.target is None:
        return ""
    sign = ">=" if f.better == HIGHER else "<="
    met = f.met
    verdict = "met" if met else ("NOT met" if met is False else "-")
    if met is False and not (isinstance(f.value, (int, float)) and math.isfinite(f.value) and math.isfinite(f.target)):
        verdict = "NOT met (not finite)"
    return f"{sign} {_fmt(f.target)}  {verdict}"


def format_report(figures: list[Figure], float_ops: list[dict], meta: dict,
                  comparisons: list[Comparison] | None = None, notes: list[str] | None = None) -> str:
    """All figures by section; with comparisons, each beside the baseline's value and their ratio."""
    by_key = {c.key: c for c in comparisons or []}
    width = max(len(f.label) for f in figures)
    lines = [f"hil bench{' --quick' if meta.get('quick') else ''}: {meta.get('git_revision')} on {meta.get('host')}, "
             f"{meta.get('date')}, load average {meta.get('load_avg_1min')} on {os.cpu_count()} cores, "
             f"best of {meta.get('repeat', 1)} for wall-timed figures"]
    for section, title in SECTIONS:
        rows = [f for f in figures if f.section == section]
        if not rows:
            continue
        lines += ["", title, "-" * len(title)]
        last_how = None
        for f in rows:
            value = f"{_fmt(f.value)} {f.unit}".strip()
            line = f"{f.label:<{width}}  {value:<22} {_target_text(f):<22}"
            cmp = by_key.get(f.key)
            if cmp is not None:
                ratio = "-" if cmp.ratio is None else f"x{cmp.ratio:.3g}"
                line += f" baseline {_fmt(cmp.baseline)} ({ratio}, {cmp.verdict})"
            lines.append(line.rstrip())
            how = "" if f.how == last_how else f" {f.how}"   # a run of rows measured alike says it once
            lines.append(f"{'':<{width}}    [{f.key}]{how}")
            last_how = f.how
        if section == "cycles" and float_ops:
            lines += ["", "  soft-float calls per control period (median; measured cost, and avr-libc's):",
                      f"  {'op':<12}{'calls':>7}{'measured cyc/call':>19}{'avr-libc':>10}"]
            for op in float_ops:
                measured = op["measured_cycles_per_call"]
                lines.append(f"  {op['op']:<12}{_fmt(op['calls_per_step']):>7}"
                             f"{(_fmt(round(measured, 1)) if measured else '-'):>19}"
                             f"{_fmt(op.get('avr_libc_cycles', op['cost_cycles'])):>10}")
    if comparisons is not None:
        worse = [c.key for c in comparisons if c.verdict == "worse"]
        bad = [f"{c.key} {c.verdict[len('not finite '):]}" for c in comparisons if c.verdict.startswith("not finite")]
        lines += ["", f"baseline: {len(comparisons)} figures compared, {len(worse)} worse by more than 10 %"
                  + (f": {', '.join(worse)}" if worse else "")
                  + (f"; {len(bad)} not finite: {', '.join(bad)}" if bad else "")]
    for note in notes or []:
        lines.append(f"note: {note}")
    lines.append(f"(benchmark took {meta.get('bench_wall_s', 0):.1f} s wall)")
    return "\n".join(lines)
