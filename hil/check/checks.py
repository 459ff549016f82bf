"""The comparisons of ``hil check``: each figure against its tolerance or the baseline, one CheckItem each."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..params import F_CPU_HZ
from .tolerances import GROWTH_SIGNALS, SIGNALS, Tolerances

# the figures held to the baseline: a slowdown of any of them past [timing] vs_baseline_pct fails
TIMING_GATED = tuple(f"{series}_{stat}" for series in ("step_cycles", "loop_cycles") for stat in ("median", "p99", "max"))


@dataclass
class CheckItem:
    """One comparison: its group (numerics, budget, timing, resources, tracking), value, limit and verdict.

    ``budget`` holds the absolute cycle budgets, ``timing`` the comparison with the baseline."""

    name: str
    group: str
    passed: bool
    value: float | None
    limit: float | None
    detail: str = ""
    skipped: bool = False


@dataclass
class CheckReport:
    """Everything one ``hil check`` found."""

    file: str
    baseline: str | None
    firmware: str | None
    tolerances_version: int
    items: list[CheckItem]
    figures: dict
    baseline_figures: dict | None
    notes: list[str] = field(default_factory=list)
    timing_deltas: dict | None = None       # step by step against the baseline (timing_deltas)

    @property
    def failed(self) -> list[CheckItem]:
        return [i for i in self.items if not i.passed and not i.skipped]

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0

    def reasons(self) -> list[str]:
        """Groups with a failing item, e.g. ['timing']."""
        return sorted({i.group for i in self.failed})

    def to_json(self) -> dict:
        d = asdict(self)
        d.update(exit_code=self.exit_code, passed=not self.failed, regressions=self.reasons())
        return d


def _le(items, name, group, value, limit, detail=""):
    """value <= limit; None skips (no data); a NaN or infinity on either side fails, naming which side."""
    if value is None or limit is None:
        items.append(CheckItem(name, group, True, value, limit, detail or "no data", skipped=True))
        return
    value, limit = float(value), float(limit)
    if not math.isfinite(value):
        items.append(CheckItem(name, group, False, value, limit, f"this run's figure is {value} (not a finite number: "
                               f"a NaN or infinity in what the firmware sent or the recording holds); {detail}"))
        return
    if not math.isfinite(limit):
        items.append(CheckItem(name, group, False, value, limit, f"the limit is {limit} (not a finite number: the "
                               f"baseline's figure or the tolerance is NaN or infinite); {detail}"))
        return
    items.append(CheckItem(name, group, bool(value <= limit), value, limit, detail))


def numerics_checks(fig: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    items: list[CheckItem] = []
    for sig in SIGNALS:
        f, t = fig["numerics"][sig], tol.signal(sig)
        if not f.get("n"):
            items.append(CheckItem(f"numerics.{sig}", "numerics", False, None, None,
                                   "no firmware samples matched a reference step"))
            continue
        _le(items, f"numerics.{sig}.max_abs", "numerics", f["max_abs"], t["max_abs"], "max |fw - ref|")
        _le(items, f"numerics.{sig}.max_rel", "numerics", f["max_rel"], t["max_rel"],
            f"max |fw - ref| / |ref| where |ref| >= {t.get('rel_floor', 0):g}")
        _le(items, f"numerics.{sig}.ulp_p99", "numerics", f["ulp_p99"], t["ulp_p99"], "99th percentile ULP distance")
        if base is not None and base["numerics"][sig].get("n"):
            for q in ("ulp_p50", "ulp_p90", "ulp_p99"):
                b = base["numerics"][sig][q]
                _le(items, f"numerics.{sig}.{q}_vs_baseline", "numerics", f[q],
                    b * float(t["ulp_ratio"]) + float(t["ulp_slack"]),
                    f"baseline {b:g} ULP x {t['ulp_ratio']:g} + {t['ulp_slack']:g}")
        if sig in GROWTH_SIGNALS:
            floor = float(t["growth_floor"])
            _le(items, f"numerics.{sig}.growth", "numerics", f["last_window_abs"],
                max(f["first_window_abs"], floor) * float(t["growth_ratio"]),
                f"mean error in the last vs first {100 * tol.data['numerics'].get('growth_window', 0.1):g} % "
                f"of the run (slope {f['slope_abs_per_s']:.3g}/s)")
    return items


def link_loss_items(fig: dict) -> list[CheckItem]:
    """The firmware's link losses, named and counted: their LINK_LOSS replies are left out of every comparison
    (no step ran), and the reference entered loss before the frame each ended on, as the firmware had."""
    ll = fig["run"].get("link_losses") or {}
    if not ll.get("episodes"):
        return []
    at = ", ".join(f"{t:.2f}" for t in ll["resumed_at_s"][:8]) + (" ..." if ll["episodes"] > 8 else "")
    return [CheckItem("link.losses", "link", True, float(ll["episodes"]), None,
                      f"{ll['episodes']} link-loss episodes declared by the firmware: {ll['loss_replies']} LINK_LOSS "
                      f"replies left out of the comparison; the reference re-baselined with the firmware at the "
                      f"frames of {at} s")]


def coverage_items(fig: dict, tol: Tolerances) -> list[CheckItem]:
    """The PIPELINE.md branches this input never exercised, named: a build may change them unseen. Informational
    (it passes), as a recording cannot be blamed for a branch; the goldens are what should cover them all."""
    cov = fig.get("coverage") or {}
    never = cov.get("never") or []
    inno, gate = cov.get("max_wall_innovation_m"), cov.get("wall_gate_m")
    extra = f"; largest wall innovation {inno:.3f} m" + (f" (WALL_GATE {gate:g} m)" if gate else "") if inno else ""
    return [CheckItem("coverage.unexercised_branches", "coverage", True, float(len(never)), None,
                      ("never exercised by this input, so unchecked: " + ", ".join(never) if never
                       else "every counted branch exercised") + extra)]


def discrete_checks(fig: dict, tol: Tolerances) -> list[CheckItem]:
    """Duties and the HIL_STATUS bits the reference computes, against the reference ([numerics.duty], [status])."""
    items: list[CheckItem] = []
    d, t = fig["discrete"]["duty"], tol.data["numerics"].get("duty", {})
    if not d["n"]:
        items.append(CheckItem("numerics.duty", "numerics", False, None, None,
                               "no firmware duty matched a reference step"))
    else:
        why = "" if d["nonzero_in_reference"] else " (every duty 0 in the reference too: no battery reading)"
        _le(items, "numerics.duty.max_abs_counts", "numerics", d["max_abs_counts"], t.get("max_abs_counts", 1),
            f"largest |fw - ref| duty, PWM counts, over {d['n']} wheel duties{why}")
        _le(items, "numerics.duty.off_by_one_fraction", "numerics", d["off_by_one_fraction"],
            t.get("off_by_one_fraction", 0.005), f"share of wheel duties one count off the reference ({d['off_by_one']})")
        _le(items, "numerics.duty.dead_band_mismatches", "numerics", d["dead_band_mismatches"],
            t.get("dead_band_mismatches", 0), "duties the firmware zeroes where the reference drives, or drives "
            "where it is 0" + (f" (first at {d['dead_band_first_at_s']:.2f} s)" if d["dead_band_first_at_s"] is not None
                               else ""))
    limit = tol.data.get("status", {}).get("mismatching_steps", 0)
    for name, st in fig["discrete"]["status"].items():
        where = f", first at {st['first_at_s']:.2f} s" if st["first_at_s"] is not None else ""
        _le(items, f"status.{name}", "status", st["mismatches"], limit,
            f"steps where HIL_STATUS_{name} differs from the reference's (set: firmware {st['firmware_set']}, "
            f"reference {st['reference_set']}{where})")
    return items


def timing_checks(fig: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    items: list[CheckItem] = []
    tm = fig["timing"]
    if tm.get("board") == "host":
        return host_timing_checks(tm, base, tol)
    io = tm.get("io", "serial")
    step_budget, loop_budget = tol.budget(tm["rate_hz"], io)
    which = " (pins mode: with the drivers' interrupt load)" if io == "pins" else ""
    _le(items, "budget.step_cycles", "budget", tm["step_cycles_max"], step_budget,
        f"largest HIL_ACTUATOR.step_cycles against the budget at {tm['rate_hz']:g} Hz{which}")
    _le(items, "budget.loop_cycles", "budget", tm["loop_cycles_max"], loop_budget,
        f"largest HIL_TELEMETRY.loop_cycles against the budget at {tm['rate_hz']:g} Hz{which}")
    if base is not None:
        pct = float(tol.data["timing"]["vs_baseline_pct"])
        realtime = [name for name, f in (("this run", fig), ("the baseline", base)) if f["run"].get("realtime")]
        for key in TIMING_GATED:
            b, v = base["timing"].get(key), tm.get(key)
            if realtime and not key.endswith("_median"):
                items.append(CheckItem(f"timing.{key}_vs_baseline", "timing", True, v, b, f"skipped: {realtime[0]} "
                                       "ran in real time, where the UART's interrupts land in the step at instants the "
                                       "host's clock sets: its p99 and max are not the build's; the median (AVR "
                                       "cycles) is gated", skipped=True))
                continue
            change = f" (this build {v - b:+.0f} cycles, {100 * (v - b) / b:+.2f} %)" if b and v is not None else ""
            _le(items, f"timing.{key}_vs_baseline", "timing", v,
                None if b is None else b * (1 + pct / 100), f"baseline {b:g} + {pct:g} %{change}" if b is not None
                else "the baseline has no such figure")
    return items


def host_timing_checks(tm: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    """The host build's timing: its figures are nanoseconds of the host's clock, not AVR cycles, so they are
    held to the control period ([timing.host]), and not to the baseline (other processes share the CPU)."""
    items: list[CheckItem] = []
    t = tol.data["timing"].get("host", {})
    hz = tm.get("clock_hz") or 1e9
    period = hz / tm["rate_hz"]
    unit = "ns" if hz == 1e9 else f"ticks of {hz:g} Hz"
    for key, series, frac in (("step", "HIL_ACTUATOR.step_cycles", "step_period_fraction"),
                              ("loop", "HIL_TELEMETRY.loop_cycles", "loop_period_fraction")):
        f = float(t.get(frac, 1.0))
        _le(items, f"budget.host_{key}", "budget", tm[f"{key}_cycles_max"], period * f,
            f"largest {series} on the host build ({unit} of the host's clock) against {f:g} of the "
            f"{1e3 / tm['rate_hz']:g} ms period")
    if base is not None:
        items.append(CheckItem("timing.vs_baseline", "timing", True, None, None,
                               "skipped: the host build's figures are the host clock's, which other processes "
                               "share: not reproducible enough for a 2 % gate (check the AVR build for that)",
                               skipped=True))
    return items


def resource_checks(fig: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    items: list[CheckItem] = []
    r, t = fig["resources"], tol.data["resources"]
    src = f"from {r['sizes_from']}" if r.get("sizes_from") else "no ELF at hand: give --firmware"
    _le(items, "resources.flash_bytes", "resources", r["flash_bytes"], t["flash_bytes"], src)
    _le(items, "resources.sram_static_bytes", "resources", r["sram_static_bytes"], t["sram_static_bytes"], src)
    if r["sram_static_bytes"] is not None and r["stack_high_water_bytes"] is not None:
        _le(items, "resources.sram_total_bytes", "resources", r["sram_static_bytes"] + r["stack_high_water_bytes"],
            t["sram_total_bytes"], "static SRAM + stack high-water")
    if base is not None:
        b = base["resources"]
        for key, pct_key in (("flash_bytes", "flash_vs_baseline_pct"), ("sram_static_bytes", "sram_vs_baseline_pct")):
            lim = None if b.get(key) is None else b[key] * (1 + float(t[pct_key]) / 100)
            _le(items, f"resources.{key}_vs_baseline", "resources", r.get(key), lim,
                f"baseline {b.get(key)} + {t[pct_key]:g} %")
        bs = b.get("stack_high_water_bytes")
        _le(items, "resources.stack_high_water_vs_baseline", "resources", r.get("stack_high_water_bytes"),
            None if bs is None else bs + float(t["stack_vs_baseline_bytes"]),
            f"baseline {bs} B + {t['stack_vs_baseline_bytes']:g} B")
    return items


def tracking_checks(fig: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    items: list[CheckItem] = []
    if base is None:
        return items
    f, b, t = fig["tracking"], base["tracking"], tol.data["tracking"]
    if not f.get("available") or not b.get("available"):
        why = "this file has no /plant/truth (an open-loop replay: the plant does not answer)" if not f.get(
            "available") else "the baseline has no /plant/truth"
        items.append(CheckItem("tracking", "tracking", True, None, None, f"skipped: {why}", skipped=True))
        return items
    realtime = [name for name, x in (("this run", fig), ("the baseline", base)) if x.get("run", {}).get("realtime")]
    pct = float(t["realtime_vs_baseline_pct"] if realtime else t["vs_baseline_pct"]) / 100
    for key, slack in (("rms_position_error_m", t["position_slack_m"]), ("max_position_error_m", t["position_slack_m"]),
                       ("final_position_error_m", t["position_slack_m"]),
                       ("rms_heading_error_deg", t["heading_slack_deg"])):
        if realtime and key == "final_position_error_m":
            # one instant's error, where the host's lateness in a real-time run left the last steps: the
            # whole-run figures (RMS, max) are compared, this one is reported
            items.append(CheckItem(f"tracking.{key}_vs_baseline", "tracking", True, f[key], b[key],
                                   f"skipped: {realtime[0]} ran in real time (the last instant's error depends on "
                                   "where its late steps fell); RMS and max are compared", skipped=True))
            continue
        _le(items, f"tracking.{key}_vs_baseline", "tracking", f[key], b[key] * (1 + pct) + float(slack),
            f"baseline {b[key]:.4g} + {100 * pct:g} % + {slack:g}")
    return items


MEASURED_STATS = ("median", "p99", "max")


def measured_checks(fig: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    """The rig's own timing (wire latency, awake cycles per kind of period) against the baseline, and the
    firmware's self-report against it. A simavr run that cannot be measured fails; other targets skip."""
    items: list[CheckItem] = []
    m = fig.get("measured") or {}
    t = tol.data["timing"].get("measured", {})
    if not m.get("available"):
        items.append(CheckItem("timing.measured", "timing", not m.get("sim"), None, None,
                               f"no measured timing: {m.get('why') or 'not a simavr run'}", skipped=not m.get("sim")))
        return items
    per = fig["timing"].get("cycles_per_period") or (F_CPU_HZ / fig["timing"]["rate_hz"])
    worst_awake = max((k["max"] for k in m["awake"].values() if k["max"] is not None), default=None)
    _le(items, "budget.awake_cycles_max", "budget", worst_awake, per,
        "measured: the busiest period's awake cycles (bridge count) against the period's cycles")
    _le(items, "selfreport.step_cycles_vs_wire_latency", "selfreport", m["reported_over_wire_max"],
        float(t.get("reported_over_wire_cycles", 0)),
        "reported HIL_ACTUATOR.step_cycles less the measured wire latency that contains the step, at worst"
        + (f" (at {m['reported_over_wire_at_s']:.2f} s)" if m.get("reported_over_wire_at_s") is not None else ""))
    _le(items, "selfreport.loop_cycles_vs_awake", "selfreport", m["loop_over_awake_max"],
        float(t.get("reported_over_wire_cycles", 0)),
        "reported HIL_TELEMETRY.loop_cycles less the measured awake cycles of its period and the next, at worst")
    bm = (base or {}).get("measured") or {}
    if base is None:
        return items
    if not bm.get("available") and base["run"].get("realtime"):
        items.append(CheckItem("timing.measured_vs_baseline", "timing", True, None, None,
                               "skipped: the baseline ran in real time (no emulator counted its cycles); this run's "
                               "measured figures are held to the budget and to its own self-report above",
                               skipped=True))
        return items
    if not bm.get("available"):
        items.append(CheckItem("timing.measured_vs_baseline", "timing", False, None, None,
                               f"the baseline has no measured timing: {bm.get('why') or 'not measured'}"))
        return items
    pct = float(tol.data["timing"]["vs_baseline_pct"])
    for stat in MEASURED_STATS:
        _measured_vs(items, f"timing.wire_latency_cycles_{stat}_vs_baseline", m["latency"][stat],
                     bm["latency"][stat], pct, "measured wire latency (frame's last byte in -> reply's first out)")
    for kind, b in bm["awake"].items():
        f = m["awake"].get(kind)
        if f is None:
            items.append(CheckItem(f"timing.awake_cycles[{kind}]_vs_baseline", "timing", False, None, None,
                                   f"this run has no period of kind {kind}, the baseline has {b['n']}"))
            continue
        for stat in MEASURED_STATS:
            _measured_vs(items, f"timing.awake_cycles[{kind}].{stat}_vs_baseline", f[stat], b[stat], pct,
                         f"measured awake cycles per period ({kind}: {f['n']} periods)")
    slack = float(t.get("selfreport_cycles", 200))
    for stat in ("median", "max"):
        v, b = m["unaccounted"][stat], bm["unaccounted"][stat]
        rep_v = fig["timing"].get(f"step_cycles_{stat}")
        _le(items, f"selfreport.unaccounted_cycles_{stat}_vs_baseline", "selfreport", v,
            None if b is None else b + slack,
            f"wire latency less the reported step: {stat} {v:g} here against {b:g} in the baseline + {slack:g} "
            f"(reported step {stat} {rep_v}, measured latency {stat} {m['latency'][stat]:g})"
            if v is not None and b is not None else "no step matched")
    return items


def _measured_vs(items, name, v, b, pct, what):
    change = f" (this build {v - b:+.0f} cycles, {100 * (v - b) / b:+.2f} %)" if b and v is not None else ""
    _le(items, name, "timing", v, None if b is None else b * (1 + pct / 100), f"{what}: baseline {b} + {pct:g} %{change}")
