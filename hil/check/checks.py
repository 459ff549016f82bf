"""The comparisons of ``hil check``: each figure against its tolerance or the baseline, one CheckItem each."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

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
    if value is None or limit is None:
        items.append(CheckItem(name, group, True, value, limit, detail or "no data", skipped=True))
        return
    items.append(CheckItem(name, group, bool(value <= limit), float(value), float(limit), detail))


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


def timing_checks(fig: dict, base: dict | None, tol: Tolerances) -> list[CheckItem]:
    items: list[CheckItem] = []
    tm = fig["timing"]
    io = tm.get("io", "serial")
    step_budget, loop_budget = tol.budget(tm["rate_hz"], io)
    which = " (pins mode: with the drivers' interrupt load)" if io == "pins" else ""
    _le(items, "budget.step_cycles", "budget", tm["step_cycles_max"], step_budget,
        f"largest HIL_ACTUATOR.step_cycles against the budget at {tm['rate_hz']:g} Hz{which}")
    _le(items, "budget.loop_cycles", "budget", tm["loop_cycles_max"], loop_budget,
        f"largest HIL_TELEMETRY.loop_cycles against the budget at {tm['rate_hz']:g} Hz{which}")
    if base is not None:
        pct = float(tol.data["timing"]["vs_baseline_pct"])
        for key in TIMING_GATED:
            b, v = base["timing"].get(key), tm.get(key)
            change = f" (this build {v - b:+.0f} cycles, {100 * (v - b) / b:+.2f} %)" if b and v is not None else ""
            _le(items, f"timing.{key}_vs_baseline", "timing", v,
                None if b is None else b * (1 + pct / 100), f"baseline {b:g} + {pct:g} %{change}" if b is not None
                else "the baseline has no such figure")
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
    pct = float(t["vs_baseline_pct"]) / 100
    for key, slack in (("rms_position_error_m", t["position_slack_m"]), ("max_position_error_m", t["position_slack_m"]),
                       ("final_position_error_m", t["position_slack_m"]),
                       ("rms_heading_error_deg", t["heading_slack_deg"])):
        _le(items, f"tracking.{key}_vs_baseline", "tracking", f[key], b[key] * (1 + pct) + float(slack),
            f"baseline {b[key]:.4g} + {100 * pct:g} % + {slack:g}")
    return items
