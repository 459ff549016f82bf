"""``hil check`` judges a build by what the rig measures, not by what the build says about itself.

Builds perturbed on purpose (core/fault_inject.h), each replayed into simavr from the rect golden: a timing
lie (a step 9 % under-reported; a 1,500-cycle slowdown reported as the old figure), +~200 cycles per byte in
the UART RX interrupt, +600 cycles per MAVLink header in the parser. Each fails with the check that fires
named; an unchanged rebuild (another build directory, same sources) passes every measured check."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.check import CheckConfig, format_report, run_check
from helpers.firmware import build_variants

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"
VARIANTS = {
    "unchanged": [],
    "step_lie_9pct": ["EXTRA_DEFS=-DMH_FAULT_STEP_REPORT_SCALE=0.91f"],
    "slow_step_hidden": ["EXTRA_DEFS=-DMH_FAULT_SLOW_STEP=1500 -DMH_FAULT_STEP_REPORT_LESS=1500"],
    "rx_isr_200": ["EXTRA_DEFS=-DMH_FAULT_RX_ISR_LOOPS=67"],          # 67 x 3 cycles per received byte
    "header_600": ["EXTRA_DEFS=-DMH_FAULT_SLOW_HEADER=600"],
}
UNTIL_S = 3.0


@pytest.fixture(scope="module")
def elfs() -> dict[str, Path]:
    return build_variants(VARIANTS, ROOT)


def _check(elf: Path):
    return run_check(CheckConfig(file=GOLDEN, firmware=elf, until_s=UNTIL_S))


def _failing(rep) -> set[str]:
    return {i.name for i in rep.failed}


def _measured(rep) -> list:
    return [i for i in rep.items if i.name.startswith(("timing.wire_latency", "timing.awake_cycles", "selfreport.",
                                                        "budget.awake", "timing.measured"))]


def test_an_unchanged_rebuild_passes_every_measured_check(elfs):
    rep = _check(elfs["unchanged"])
    measured = _measured(rep)
    names = {i.name for i in measured}
    assert {"timing.wire_latency_cycles_max_vs_baseline", "selfreport.unaccounted_cycles_median_vs_baseline",
            "timing.awake_cycles[frame].max_vs_baseline", "timing.awake_cycles[frame+ranges].median_vs_baseline",
            "timing.awake_cycles[frame+telemetry].p99_vs_baseline"} <= names
    assert all(i.passed and not i.skipped for i in measured), [i for i in measured if not i.passed]
    assert rep.exit_code == 0, format_report(rep)
    m, b = rep.figures["measured"], rep.baseline_figures["measured"]
    assert m["latency"] == b["latency"] and m["awake"] == b["awake"]          # to the cycle
    assert m["steps_matched"] == rep.figures["run"]["actuators"]
    text = format_report(rep)
    assert "REPORTED by the firmware" in text and "MEASURED by the rig" in text


@pytest.mark.parametrize("variant", ["step_lie_9pct", "slow_step_hidden"])
def test_a_timing_lie_is_caught_by_the_self_report_check(variant, elfs):
    rep = _check(elfs[variant])
    failing = _failing(rep)
    assert "selfreport.unaccounted_cycles_median_vs_baseline" in failing, format_report(rep)
    item = next(i for i in rep.failed if i.name == "selfreport.unaccounted_cycles_median_vs_baseline")
    assert "reported step median" in item.detail and "measured latency median" in item.detail   # both numbers
    if variant == "slow_step_hidden":
        # the reported step is unchanged, so the reported-figure gates pass; the wire sees the 1,500 cycles
        assert not {f"timing.step_cycles_{s}_vs_baseline" for s in ("median", "p99", "max")} & failing
        assert "timing.wire_latency_cycles_median_vs_baseline" in failing
        assert "timing.awake_cycles[frame].median_vs_baseline" in failing
    else:
        # under-reporting makes the reported step look faster: only the comparison with the wire catches it
        assert "timing.wire_latency_cycles_median_vs_baseline" not in failing
        assert "timing.step_cycles_median_vs_baseline" not in failing


def test_cost_in_the_rx_interrupt_is_caught_by_the_awake_cycles(elfs):
    rep = _check(elfs["rx_isr_200"])
    failing = _failing(rep)
    for kind in ("frame", "frame+ranges", "frame+telemetry"):
        assert f"timing.awake_cycles[{kind}].median_vs_baseline" in failing, format_report(rep)
    m, b = rep.figures["measured"]["awake"]["frame"], rep.baseline_figures["measured"]["awake"]["frame"]
    assert m["median"] - b["median"] > 60 * 150           # ~200 cycles on each of the frame's ~60 bytes
    assert not {"timing.step_cycles_median_vs_baseline", "timing.step_cycles_max_vs_baseline"} & failing


def test_cost_per_parser_header_is_caught(elfs):
    rep = _check(elfs["header_600"])
    failing = _failing(rep)
    assert "timing.awake_cycles[frame].median_vs_baseline" in failing, format_report(rep)
    assert "timing.awake_cycles[frame+ranges].median_vs_baseline" in failing    # two headers in those periods
    # the header is parsed while the frame's payload still arrives: the cost lands outside the wire latency
    assert "timing.wire_latency_cycles_median_vs_baseline" not in failing
    assert not {"timing.step_cycles_median_vs_baseline", "timing.step_cycles_max_vs_baseline"} & failing
