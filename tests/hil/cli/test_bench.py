"""``hil bench``: it runs, emits every figure with a sane type and range, compares with a baseline,
and the bridge's --count-calls profiler counts soft-float calls exactly (checked on a firmware
whose calls are known). Never asserts speed: figures are printed, not judged, here."""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
from pathlib import Path

import pytest

from hil.bench import BenchError, Figure, compare, load_baseline
from hil.bench.callcount import CountingBridge
from hil.bench.floatops import counted_addresses, elf_symbols
from hil.cli import main
from hil.link.bridge import BridgeClient, BridgeConfig
from hil.paths import make_bridge
from helpers.elf import elf_section_sizes

# key -> (lower bound, upper bound or None); every one must be a finite number in range
NUMERIC_KEYS = {
    "reference_sim_speed": (0, None), "sim_session_rtf": (0, None), "sim_session_rtf_recorded": (0, None),
    "step_cycles_min": (1, None), "step_cycles_median": (1, None), "step_cycles_max": (1, None),
    "loop_cycles_min": (1, None), "loop_cycles_median": (1, None), "loop_cycles_max": (1, None),
    "step_cycles_floor": (1, None), "step_floor_ratio": (1.0, None), "float_calls_per_step": (1, None),
    "float_cycles_avr_libc": (1, None),
    "float_cycles_per_step": (1, None), "busy_cycles_per_step": (1, None), "cpu_load": (0, 1),
    "replay_identical_fraction": (0, 1),
    "sram_static_bytes": (1, 8192), "stack_high_water_bytes": (1, 8192), "stack_high_water_painted_bytes": (1, 8192),
    "flash_bytes": (1, 262144), "sram_free_bytes": (0, 8192),
    "link_bytes_per_step_tx": (1, None), "link_bytes_per_step_rx": (1, None), "link_utilization": (0, 1),
    "link_rate_limit_hz": (0, None), "cpu_rate_limit_hz": (0, None), "cpu_rate_limit_loop_hz": (0, None),
    "cpu_rate_limit_busy_hz": (0, None), "max_rate_hz": (0, None), "busy_cycles_busiest": (1, None),
    "link_utilization_500000": (0, 1), "link_utilization_1000000": (0, 1),
    "mcap_write_msgs_per_s": (0, None), "mcap_read_msgs_per_s": (0, None), "replay_msgs_per_s": (0, None),
}


def bench_json(capsys, *extra) -> dict:
    assert main(["bench", "--quick", "--json", "--quiet", *extra]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def quick(avr_elf, bridge_binary):
    """One ``hil bench --quick --json --hot 12`` run shared by the module's tests."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["bench", "--quick", "--json", "--quiet", "--hot", "12"])
    assert code == 0
    return json.loads(out.getvalue())


def test_quick_json_has_every_figure_in_range(quick):
    for key, (lo, hi) in NUMERIC_KEYS.items():
        value = quick[key]
        assert isinstance(value, (int, float)) and not isinstance(value, bool), (key, value)
        assert math.isfinite(value) and value >= lo and (hi is None or value <= hi), (key, value)
    assert quick["step_cycles_min"] <= quick["step_cycles_median"] <= quick["step_cycles_max"]
    assert quick["loop_cycles_median"] >= quick["step_cycles_median"]   # the loop contains the step
    assert quick["max_rate_hz"] == min(quick["link_rate_limit_hz"], quick["cpu_rate_limit_hz"])
    assert quick["stack_high_water_bytes"] + quick["sram_static_bytes"] <= 8192


def test_targets_state_whether_met(quick):
    targets = quick["targets"]
    assert targets["reference_sim_speed"]["target"] == 250.0
    assert targets["sim_session_rtf"]["target"] == 20.0
    met = targets["sim_session_rtf"]["met"]
    assert met == (quick["sim_session_rtf"] >= 20.0)


def test_float_ops_add_up_to_the_floor(quick):
    ops = quick["float_ops"]
    assert {op["op"] for op in ops} >= {"add", "mul"}      # the controller multiplies and adds
    assert sum(op["floor_cycles"] for op in ops) == pytest.approx(quick["step_cycles_floor"])
    assert all(op["cost_source"] == "measured" for op in ops)
    # the board's own add/sub/mul (boards/avr/fast_float.S) beat avr-libc's per call
    for op in ops:
        if op["op"] in ("add", "sub", "mul"):
            assert op["measured_cycles_per_call"] < op["avr_libc_cycles"], op
    assert quick["step_cycles_floor"] < quick["float_cycles_avr_libc"]


def test_figures_agree_with_independent_measures(quick, avr_elf):
    """Each expected value comes from elsewhere than the bench's own formula: the ELF's section headers,
    the ATmega2560's 16 MHz at 100 Hz (160,000 cycles a period), and a doubled baud rate."""
    sec = elf_section_sizes(avr_elf)
    assert quick["flash_bytes"] == sec[".text"] + sec[".data"]
    assert quick["sram_static_bytes"] == sec[".data"] + sec[".bss"] + sec.get(".noinit", 0)
    assert quick["cpu_load"] == pytest.approx(quick["busy_cycles_per_step"] / 160_000, rel=1e-9)
    assert quick["link_utilization_500000"] == pytest.approx(2 * quick["link_utilization_1000000"], rel=1e-9)
    # 8N1: 10 bits a byte; the busier way's bytes per step at the 500,000 baud default, 100 Hz
    busier = max(quick["link_bytes_per_step_tx"], quick["link_bytes_per_step_rx"])
    assert quick["link_utilization"] == pytest.approx(busier * 10 * 100 / 500_000, rel=1e-9)


def test_replay_reproduces_the_session_exactly(quick):
    assert quick["replay_identical_fraction"] == 1.0
    assert quick["stack_high_water_painted_bytes"] >= quick["stack_high_water_bytes"] > 0


def test_baseline_gives_ratios(quick, tmp_path, capsys):
    base = dict(quick, sim_session_rtf=quick["sim_session_rtf"] * 2, flash_bytes=quick["flash_bytes"] // 2)
    path = tmp_path / "base.json"
    path.write_text(json.dumps(base))
    out = bench_json(capsys, "--baseline", str(path))
    figures = out["baseline"]["figures"]
    assert set(NUMERIC_KEYS) <= set(figures)
    assert figures["flash_bytes"]["ratio"] == pytest.approx(out["flash_bytes"] / base["flash_bytes"])
    assert figures["flash_bytes"]["ratio"] == pytest.approx(2.0, abs=2 / base["flash_bytes"])   # half the flash
    assert figures["flash_bytes"]["verdict"] == "worse"          # twice the flash is worse
    assert figures["sram_static_bytes"]["verdict"] == "same"


def test_compare_verdicts_follow_the_better_direction():
    figs = [Figure("a", "a", 30.0, "x", "", 20.0, "higher"), Figure("b", "b", 30.0, "B", "", None, "lower"),
            Figure("c", "c", 10.0, "B", "", None, "info"), Figure("d", "d", None, "B", "")]
    got = {c.key: c for c in compare(figs, {"a": 15.0, "b": 15.0, "c": 10.5, "d": 3})}
    assert got["a"].verdict == "better" and got["a"].ratio == 2.0
    assert got["b"].verdict == "worse"
    assert got["c"].verdict == "same"
    assert "d" not in got                                          # no value now: not compared


def test_bad_baseline_is_one_clear_error(tmp_path):
    with pytest.raises(BenchError, match="not found"):
        load_baseline(tmp_path / "missing.json")
    junk = tmp_path / "junk.json"
    junk.write_text("[1, 2")
    with pytest.raises(BenchError, match="not readable JSON"):
        load_baseline(junk)
    empty = tmp_path / "empty.json"
    empty.write_text('{"note": "x"}')
    with pytest.raises(BenchError, match="no benchmark figures"):
        load_baseline(empty)
    assert main(["bench", "--quick", "--baseline", str(junk)]) == 2


# ---------------------------------------------------------------- the bridge's call counter

OPS_FIRMWARE = r"""
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <math.h>
volatile float a = 1.5f, b = 2.25f, r;
volatile unsigned ticks;
#ifdef WITH_IRQ
ISR(TIMER0_OVF_vect) { ++ticks; }
#endif
int main(void) {
#ifdef WITH_IRQ
  TCCR0B = _BV(CS00); /* overflow every 256 cycles: interrupts land inside the float routines */
  TIMSK0 = _BV(TOIE0);
  sei();
#endif
  for (int i = 0; i < 7; i++) r = a * b;
  for (int i = 0; i < 3; i++) r = a + b;
  for (int i = 0; i < 2; i++) r = a - b;   /* __subsf3 falls through into __addsf3: not an add */
  r = a / b;
  r = sinf(a);                             /* calls the internal __mulsf3x etc.: not counted again */
  cli();
  sleep_cpu();                             /* simavr: cpu_Done */
  return 0;
}
"""


def build_ops_firmware(tmp_path: Path, irq: bool) -> Path:
    src = tmp_path / "ops.c"
    src.write_text(OPS_FIRMWARE)
    elf = tmp_path / f"ops{'_irq' if irq else ''}.elf"
    cmd = ["avr-gcc", "-mmcu=atmega2560", "-Os", "-o", str(elf), str(src), "-lm"] + (["-DWITH_IRQ"] if irq else [])
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return elf


@pytest.mark.parametrize("irq", [False, True], ids=["quiet", "with-interrupts"])
def test_count_calls_is_exact(tmp_path, irq):
    make_bridge()
    elf = build_ops_firmware(tmp_path, irq)
    counted = counted_addresses(elf_symbols(elf))
    bridge = CountingBridge(BridgeConfig(elf=elf), [c.addr for c in counted])
    try:
        reply = bridge.run(10_000_000)
        counts = bridge.call_counts()
    finally:
        bridge.close()
    assert reply.state == "done"
    by_op = {c.op.name: n for c, n in zip(counted, counts)}
    assert [n.addr for n in counts] == [c.addr for c in counted]
    assert {op: n.calls for op, n in by_op.items()} == {"mul": 7, "add": 3, "sub": 2, "div": 1, "sin": 1}
    assert all(n.cycles > 20 * n.calls for n in counts)            # entry to return, tens of cycles at least
    assert by_op["sin"].cycles / by_op["sin"].calls > by_op["mul"].cycles / by_op["mul"].calls


def test_bridge_without_count_calls_answers_zero_counters(avr_elf):
    make_bridge()
    client = BridgeClient(BridgeConfig(elf=avr_elf))
    try:
        client._send(b"C")
        assert client._read(3) == b"c\x00\x00"
        client.run(1000)                                           # the rest of the protocol is unchanged
    finally:
        client.close()


@pytest.mark.parametrize("arg", ["0x6256,zz", "", "0x40000"])
def test_bad_count_calls_is_a_one_line_error(avr_elf, arg):
    bridge = make_bridge()
    done = subprocess.run([str(bridge), "--count-calls", arg, str(avr_elf)], input=b"Q", capture_output=True,
                          timeout=20)
    assert done.returncode == 2 and done.stdout == b""
    lines = done.stderr.decode().strip().splitlines()
    assert len(lines) == 1 and "--count-calls" in lines[0], lines


def test_hot_profile_accounts_for_the_awake_cycles(quick):
    """--hot: the bridge's per-address cycles add up to what its sleep counter says the CPU was awake, and
    map to the routines and source lines that must be there."""
    hot = quick["hotspots"]
    per_period = hot["awake_cycles"] / hot["periods"]
    assert 0.8 * quick["busy_cycles_per_step"] < per_period < 1.3 * quick["busy_cycles_per_step"]
    names = {f["function"] for f in hot["functions"]}
    assert {"__addsf3", "__mulsf3", "__vector_25"} <= names      # float routines, the UART RX interrupt
    assert len(hot["functions"]) == 12 and len(hot["lines"]) == 12
    shares = [f["share"] for f in hot["functions"]]
    assert all(0 < s <= 1 for s in shares) and sum(shares) <= 1 + 1e-9 and shares == sorted(shares, reverse=True)
    assert any(line["where"].split(":")[0].startswith(("core/", "boards/avr/")) for line in hot["lines"])


def test_hot_profiles_the_busiest_period_alone(quick):
    """--hot also profiles the busiest period by itself (two replays subtracted): its awake cycles are that
    period's, it is the largest, and the 500000 / 1000000 baud utilisations scale with the baud."""
    hot = quick["hotspots_busiest"]
    assert hot["periods"] == 1
    assert 0.8 * quick["busy_cycles_busiest"] < hot["awake_cycles"] < 1.3 * quick["busy_cycles_busiest"]
    assert quick["busy_cycles_busiest"] >= quick["busy_cycles_per_step"]
    assert quick["cpu_rate_limit_busy_hz"] == pytest.approx(16e6 / quick["busy_cycles_busiest"])
    assert {"__vector_25", "__addsf3"} <= {f["function"] for f in hot["functions"]}
    assert quick["link_utilization_500000"] == pytest.approx(2 * quick["link_utilization_1000000"])
    assert quick["link_utilization"] == pytest.approx(quick["link_utilization_500000"])   # the default baud


def test_hot_rejects_a_negative_count(capsys):
    assert main(["bench", "--quick", "--quiet", "--hot", "-1"]) == 2
    assert "--hot -1 must be 0 or more" in capsys.readouterr().err


@pytest.mark.slow          # 50-90 s (measured at load 15); make test-all runs it
def test_campaign_throughput_keys(capsys, avr_elf, bridge_binary):
    """hil bench --campaign adds the campaign throughput as keys (figures printed, never a speed target here)."""
    figs = bench_json(capsys, "--campaign")            # figures are top-level keys
    keys = ("campaign_per_run_loop", "campaign_per_run_loop_robot", "campaign_batched_n1", "campaign_batched_n100",
            "workers_start_1", "workers_start_2", "campaign_1_worker", "campaign_2_workers", "campaign_2_workers_cold")
    for key in keys:
        assert figs[key] > 0, key


@pytest.mark.slow          # 50-90 s (measured at load 15); make test-all runs it
def test_campaign_throughput_whole_rect_figure(capsys):
    """The whole-rect cold campaign figure (the issue's 1,000-run example) is measured on as many runs as asked."""
    from hil.bench import campaign_throughput

    assert campaign_throughput.main(["--runs", "2", "--big-n", "2", "--duration", "1", "--rounds", "1",
                                     "--full-rect-runs", "2", "--json"]) == 0
    from plant.world import World, WorldConfig

    rect_s = World(WorldConfig(scenario="rect")).trajectory.duration_s
    figs = json.loads(capsys.readouterr().out)
    assert figs["full_rect_runs"] == 2 and rect_s > 500
    assert figs["campaign_2_workers_full_rect"] == pytest.approx(2 * rect_s / figs["full_rect_wall_s"], rel=1e-3)
    with pytest.raises(SystemExit) as exc:
        campaign_throughput.main(["--full-rect-runs", "-1"])
    assert exc.value.code == 2
