"""The outputs of ``hil check``: the table people read and JUnit XML for CI."""

from __future__ import annotations

from .checks import CheckReport


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
            return f"{v:.3e}"
        return f"{v:.6g}"
    return str(v)


def format_report(rep: CheckReport) -> str:
    """The table for people: one line per check, then the verdict."""
    width = max((len(i.name) for i in rep.items), default=20)
    lines = [f"hil check {rep.file}" + (f" (replayed into {rep.firmware})" if rep.firmware else "")
             + (f" against {rep.baseline}" if rep.baseline else "") + f", tolerances v{rep.tolerances_version}",
             f"{'check':<{width}}  {'result':<6}  {'value':>12}  {'limit':>12}  detail",
             "-" * (width + 50)]
    for i in rep.items:
        verdict = "skip" if i.skipped else ("ok" if i.passed else "FAIL")
        lines.append(f"{i.name:<{width}}  {verdict:<6}  {_fmt(i.value):>12}  {_fmt(i.limit):>12}  {i.detail}")
    r = rep.figures["resources"]
    lines.append(f"flash {_fmt(r['flash_bytes'])} B, static SRAM {_fmt(r['sram_static_bytes'])} B, "
                 f"stack high-water {_fmt(r['stack_high_water_bytes'])} B"
                 + (f" ({r['sizes_from']})" if r.get("sizes_from") else ""))
    lines.extend(timing_lines(rep))
    for note in rep.notes:
        lines.append(f"note: {note}")
    n_fail = len(rep.failed)
    lines.append(f"{'PASS' if not n_fail else 'REGRESSION'}: {len(rep.items) - n_fail} of {len(rep.items)} checks "
                 f"pass" + (f"; failing groups: {', '.join(rep.reasons())}" if n_fail else ""))
    return "\n".join(lines)


def timing_lines(rep: CheckReport) -> list[str]:
    """Step and loop cycles against the baseline (median, p99, max; + is slower), printed whether or not they pass."""
    tm = rep.figures.get("timing") or {}
    if not tm:
        return []
    base = (rep.baseline_figures or {}).get("timing")
    unit = "ns of the host's clock, reported" if tm.get("board") == "host" else "cycles, reported"
    lines = [f"timing ({unit}" + (", this build against the baseline; + is slower)" if base else "; no baseline)")]
    for series in ("step_cycles", "loop_cycles"):
        cells = []
        for stat in ("median", "p99", "max"):
            v = tm.get(f"{series}_{stat}")
            b = base.get(f"{series}_{stat}") if base else None
            if v is None or b is None:
                cells.append(f"{stat} {_fmt(v)}")
                continue
            d = v - b
            cells.append(f"{stat} {b:.0f} -> {v:.0f} ({d:+.0f}, {100 * d / b if b else 0:+.2f} %)")
        lines.append(f"  {series:<12} " + "   ".join(cells))
    for series, d in (rep.timing_deltas or {}).items():
        if series == "per_stage" or not d:
            continue
        if not d.get("matched"):
            lines.append(f"  {series:<12} step by step: no step matched the baseline's frame times")
            continue
        lines.append(f"  {series:<12} step by step: {d['matched']} matched, {d['slower']} slower, {d['faster']} "
                     f"faster; largest increase {d['largest_increase']:+d} at {d['largest_increase_at_s']:.2f} s, "
                     f"smallest change {d['smallest_change']:+d}")
    if rep.timing_deltas is not None:
        lines.append("  per stage: not available (the firmware reports the step's and the loop's totals only)")
    return lines + measured_lines(rep)


def measured_lines(rep: CheckReport) -> list[str]:
    """The rig's own timing figures beside the firmware's, saying which is which."""
    m = rep.figures.get("measured") or {}
    lines = ["figures: step_cycles, loop_cycles, stack high-water are REPORTED by the firmware; wire latency and "
             "awake cycles are MEASURED by the rig (bridge cycle stamps and sleep count)"]
    if not m.get("available"):
        return lines + [f"  measured: none ({m.get('why') or 'not a simavr run'})"]
    bm = (rep.baseline_figures or {}).get("measured") or {}

    def cells(f, b):
        out = []
        for stat in ("median", "p99", "max"):
            v, w = f.get(stat), (b or {}).get(stat)
            out.append(f"{stat} {_fmt(v)}" if w is None or v is None else f"{stat} {w:.0f} -> {v:.0f} ({v - w:+.0f})")
        return "   ".join(out)

    lines.append(f"  wire latency   {cells(m['latency'], bm.get('latency'))}  ({m['latency']['n']} steps)")
    lines.append(f"  unaccounted    {cells(m['unaccounted'], bm.get('unaccounted'))}  (latency - reported step)")
    for kind, f in m["awake"].items():
        lines.append(f"  awake {kind:<24} {cells(f, (bm.get('awake') or {}).get(kind))}  ({f['n']} periods)")
    return lines


def junit_xml(rep: CheckReport | None, error: str | None = None, file: str = "") -> str:
    """JUnit XML: one testcase per check (or one erroring testcase when the file could not be checked)."""
    from xml.sax.saxutils import escape, quoteattr

    if rep is None:
        return ('<?xml version="1.0" encoding="UTF-8"?>\n<testsuites><testsuite name="hil check" tests="1" '
                f'failures="0" errors="1"><testcase classname="hil.check" name={quoteattr(file or "check")}>'
                f"<error message={quoteattr(error or '')}/></testcase></testsuite></testsuites>\n")
    cases = []
    for i in rep.items:
        body = ""
        if i.skipped:
            body = f"<skipped message={quoteattr(i.detail)}/>"
        elif not i.passed:
            body = (f"<failure message={quoteattr(f'{i.name}: {_fmt(i.value)} > {_fmt(i.limit)}')}>"
                    f"{escape(i.detail)}</failure>")
        cases.append(f'  <testcase classname="hil.check.{i.group}" name={quoteattr(i.name)}>{body}</testcase>')
    skipped = sum(1 for i in rep.items if i.skipped)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<testsuites>\n'
            f'<testsuite name={quoteattr("hil check " + rep.file)} tests="{len(rep.items)}" '
            f'failures="{len(rep.failed)}" errors="0" skipped="{skipped}">\n' + "\n".join(cases)
            + "\n</testsuite>\n</testsuites>\n")
