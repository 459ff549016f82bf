"""Runs every benchmark in order and turns the measurements into ``Figure`` rows."""

from __future__ import annotations

import dataclasses
import platform
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from hil.bench import budget, measure
from hil.bench.figures import HIGHER, INFO, LOWER, Figure
from hil.bench.budget import RESOURCES
from hil.bench.floatops import avr_libc_floor, op_costs, step_floor
from hil.bench.hotspots import HotProfile, hotspots, period_hotspots
from hil.bench.profile import ReplayProfile, profile_recording
from hil.params import DEFAULT_BAUD, F_CPU_HZ
from hil.paths import FIRMWARE_ELF

RATE_HZ = 100.0                       # the configured control rate (params.toml CTRL_RATE), the default
TARGET_RATE_HZ = 400.0                # issue 15: the busiest period must fit a 400 Hz period at 16 MHz
LINK_BAUDS = (DEFAULT_BAUD, 1_000_000)  # link utilisation is reported at both (params.toml BAUD: 500000)
SRAM_STATIC_BUDGET = int(RESOURCES["sram_static_bytes"])     # hil/tolerances.toml (firmware/Makefile 'sizes' too)
FLASH_USABLE = int(RESOURCES["flash_bytes"])                 # 256 KiB minus the 8 KiB Mega bootloader


@dataclass
class BenchConfig:
    """What to measure and how long; ``quick`` shortens every part (for tests)."""

    quick: bool = False
    session_s: float | None = None        # default 25 s (quick: 1 s)
    reference_s: float | None = None      # default the full rect trajectory (quick: 5 s)
    profile_periods: int | None = None    # default every period of the recorded session (quick: 50)
    mcap_messages: int | None = None      # default 50000 (quick: 2000)
    elf: Path = FIRMWARE_ELF
    baud: int = DEFAULT_BAUD
    rate_hz: float = RATE_HZ              # control rate of the sessions; cycle and link figures are per period at it
    repeat: int = 1                       # wall-timed parts run this often; the best run is kept
    hot: int = 0                          # > 0: also profile awake cycles by address, this many top rows
    campaign: bool = False                # also the campaign throughput (batched reference, 1 and 2 workers)
    robot_s: float | None = None          # the robot-profile field session (default 20 s, quick: 1 s)
    pins: bool = False                    # also pin-level emulation's cost (--io pins beside --io serial)
    progress: Callable[[str], None] | None = None

    def resolved(self) -> "BenchConfig":
        q = self.quick
        return BenchConfig(
            quick=q, session_s=self.session_s or (1.0 if q else 25.0),
            reference_s=self.reference_s if self.reference_s is not None else (5.0 if q else None),
            profile_periods=self.profile_periods if self.profile_periods is not None else (50 if q else None),
            mcap_messages=self.mcap_messages or (2000 if q else 50000), elf=Path(self.elf), baud=self.baud,
            rate_hz=self.rate_hz,
            repeat=max(1, self.repeat), hot=max(0, self.hot), campaign=self.campaign, pins=self.pins,
            progress=self.progress, robot_s=self.robot_s or (1.0 if q else 20.0))


@dataclass
class BenchResult:
    """All figures, the per-operation float cost rows, and facts about the run."""

    figures: list[Figure]
    float_ops: list[dict]
    meta: dict
    notes: list[str] = field(default_factory=list)
    hot: HotProfile | None = None        # --hot: where the awake cycles go
    hot_busiest: HotProfile | None = None  # --hot: the same for the busiest period alone

    def values(self) -> dict:
        """key -> value of every figure (the top level of ``--json``)."""
        return {f.key: f.value for f in self.figures}

    def to_json(self) -> dict:
        out = self.values()
        out["targets"] = {f.key: {"target": f.target, "better": f.better, "met": f.met}
                          for f in self.figures if f.target is not None}
        out["float_ops"] = self.float_ops
        out["meta"] = self.meta
        out["notes"] = self.notes
        if self.hot is not None:
            out["hotspots"] = dataclasses.asdict(self.hot)
        if self.hot_busiest is not None:
            out["hotspots_busiest"] = dataclasses.asdict(self.hot_busiest)
        return out


def best_of(n: int, measure_once: Callable[[], dict], key: str) -> dict:
    """Run a wall-timed measurement n times and keep the run with the highest ``key`` (least disturbed)."""
    runs = [measure_once() for _ in range(n)]
    return max(runs, key=lambda r: r.get(key) or 0.0)


def _step(cfg: BenchConfig, text: str) -> None:
    if cfg.progress is not None:
        cfg.progress(text)


def run_bench(config: BenchConfig) -> BenchResult:
    """Measure everything; raises BenchError when a part cannot run at all."""
    from hil.session import git_revision

    cfg = config.resolved()
    t_start = time.perf_counter()
    notes: list[str] = []
    figs: list[Figure] = []

    def fig(key, label, value, unit, how, target=None, better=INFO, section=""):
        figs.append(Figure(key, label, value, unit, how, target, better, section))

    _step(cfg, "float64 reference closed loop")
    ref = best_of(cfg.repeat, lambda: measure.reference_speed(cfg.reference_s), "reference_sim_speed")
    length = "full" if cfg.reference_s is None else "first"
    fig("reference_sim_speed", "float64 reference closed loop", ref["reference_sim_speed"], "sim s / wall s",
        f"plant.sim.run_closed_loop, rect AH2 at 100 Hz, {length} {ref['reference_sim_s']:.0f} s in "
        f"{ref['reference_wall_s']:.2f} s wall", 250.0, HIGHER, "speed")

    _step(cfg, f"simavr session, {cfg.session_s:g} s, no recording")
    plain = best_of(cfg.repeat, lambda: measure.sim_session(cfg.session_s, None, cfg.elf, cfg.baud, cfg.rate_hz), "rtf")
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as tmp:
        rec_path = Path(tmp) / "bench-session.mcap"
        _step(cfg, f"simavr session, {cfg.session_s:g} s, recording")
        recorded = best_of(cfg.repeat, lambda: measure.sim_session(cfg.session_s, rec_path, cfg.elf, cfg.baud, cfg.rate_hz),
                           "rtf")
        for key, flat, what in (("sim_session_rtf", plain, "no recording"),
                                ("sim_session_rtf_recorded", recorded, "recording to MCAP")):
            fig(key, f"HIL session under simavr, {what}", flat["rtf"], "x real time",
                f"hil.session.Session, --target sim rect AH2, lockstep {cfg.rate_hz:g} Hz, {flat['sim_s']:g} s in "
                f"{flat['wall_s']:.2f} s wall", 20.0, HIGHER, "speed")
        _step(cfg, "replaying the recording with soft-float calls counted")
        pc_file = Path(tmp) / "pc-profile.txt" if cfg.hot else None
        prof = profile_recording(rec_path, cfg.elf, cfg.profile_periods, pc_profile=pc_file)
        hot = hotspots(pc_file, cfg.elf, prof.periods, cfg.hot) if pc_file is not None else None
        hot_busiest = None
        if cfg.hot and prof.busy_cycles:
            _step(cfg, "replaying up to the busiest period and past it (its own profile)")
            hot_busiest = busiest_hotspots(rec_path, cfg.elf, busiest_period(prof), Path(tmp), cfg.hot)
        _step(cfg, f"robot-profile session, field AH2, {cfg.robot_s:g} s, recording")
        robot = budget.robot_session(cfg.robot_s, cfg.elf, cfg.baud, Path(tmp) / "bench-robot.mcap")
        _step(cfg, "reading the recording back")
        read = best_of(cfg.repeat, lambda: measure.recording_read(rec_path), "replay_msgs_per_s")
        _step(cfg, "hil check on the recording")
        check = best_of(cfg.repeat, lambda: measure.check_throughput(rec_path), "check_msgs_per_s")

    _cycle_figures(fig, prof, recorded, notes, cfg.rate_hz)
    _step(cfg, "stage benchmark (both profiles)")
    budget.figures(fig, prof, robot, budget.stage_figures(notes), cfg.robot_s)
    _memory_figures(fig, measure.elf_sizes(cfg.elf), recorded, prof)
    _link_figures(fig, prof, recorded, cfg.baud, cfg.rate_hz)

    if cfg.campaign:
        from . import campaign_throughput

        _step(cfg, "campaign throughput (reference target)")
        ct = campaign_throughput.measure(duration_s=5.0 if cfg.quick else 60.0, runs=20 if cfg.quick else 1000,
                                         big_n=100 if cfg.quick else 1000, rounds=1 if cfg.quick else 2,
                                         full_rect_runs=0 if cfg.quick else 1000)
        big = 100 if cfg.quick else 1000
        for key, label, unit in campaign_throughput.LABELS[:5] + (
                (f"batched_n{big}", f"batched reference, N = {big}", "sim-s/wall-s"),) + campaign_throughput.LABELS[5:]:
            if key not in ct:
                continue
            how = (f"python -m hil.bench.campaign_throughput: rect runs of {ct['duration_s']:g} s, campaigns of "
                   f"{ct['campaign_runs']} runs, {ct['cores']} cores, numba {ct['numba_threads']} threads, "
                   f"load {ct['load_' + key]:.2f}")
            name = key if key.startswith(("campaign", "workers")) else f"campaign_{key}"
            fig(name, label, ct[key], "s" if unit == "s" else "sim s / wall s", how,
                15000.0 if key == "campaign_2_workers" else None, LOWER if unit == "s" else HIGHER, "campaign")

    if cfg.pins:
        from . import pins_cost

        _step(cfg, "pin-level emulation beside serial (robot profile, field)")
        pc = pins_cost.measure(duration_s=2.0 if cfg.quick else 10.0, rounds=1 if cfg.quick else 3)
        how = (f"python -m hil.bench.pins_cost: field AH2, robot profile, {pc['duration_s']:g} s sessions, "
               f"{pc['rounds']} rounds serial/pins alternated, medians, load {pc['load_avg_1min']:.1f}")
        for key, label, unit in (
                ("pins_wall_per_sim_s", "pins mode: wall time", "s / sim s"),
                ("pins_bridge_cpu_per_sim_s", "pins mode: bridge CPU (simavr + pins)", "s / sim s"),
                ("serial_bridge_cpu_per_sim_s", "serial mode: bridge CPU", "s / sim s"),
                ("pins_over_serial_bridge_cpu", "bridge CPU, pins / serial", "x"),
                ("pins_edges_per_sim_s", "pins mode: encoder edges driven", "edges / sim s"),
                ("pins_awake_fraction", "pins mode: AVR awake fraction", "fraction"),
                ("pins_step_cycles_max", "pins mode: longest step (robot board)", "cycles")):
            fig(key, label, pc.get(key), unit, how, None, INFO, "pins")
        _robot_figures(cfg, fig, notes)

    _step(cfg, "MCAP write throughput")
    mcap = best_of(cfg.repeat, lambda: measure.mcap_write(cfg.mcap_messages), "mcap_write_msgs_per_s")
    fig("mcap_write_msgs_per_s", "MCAP write", mcap["mcap_write_msgs_per_s"], "msg/s",
        f"hil.bench.recording.measure: {mcap['mcap_bench_messages']} small messages (raw 60 B + JSON), zstd",
        None, HIGHER, "recording")
    fig("mcap_read_msgs_per_s", "MCAP read (synthetic file)", mcap["mcap_read_msgs_per_s"], "msg/s",
        "the same file read back and decoded", None, HIGHER, "recording")
    fig("replay_msgs_per_s", "read + decode a session recording", read["replay_msgs_per_s"], "msg/s",
        f"open_recording + iter_messages over all {read['replay_messages']} messages of the recorded session",
        None, HIGHER, "recording")
    if "check_msgs_per_s" in check:
        fig("check_msgs_per_s", "hil check on that recording", check["check_msgs_per_s"], "msg/s",
            f"hil.check.run_check in-process, {check['check_wall_s']:.2f} s wall (exit code "
            f"{check['check_exit_code']})", None, HIGHER, "recording")
    else:
        fig("check_msgs_per_s", "hil check on that recording", None, "msg/s", check.get("check_note", ""),
            None, HIGHER, "recording")
        notes.append(check.get("check_note", "hil check not measured"))

    float_ops = [dict(op=c.name, calls_per_step=c.calls_per_step, measured_cycles_per_call=c.measured_cycles_per_call,
                      cost_cycles=c.cost_cycles, cost_source=c.cost_source, floor_cycles=c.floor_cycles,
                      avr_libc_cycles=c.avr_libc_cycles)
                 for c in op_costs(prof.median_calls(), prof.median_op_cycles())]
    meta = dict(quick=cfg.quick, repeat=cfg.repeat, load_avg_1min=_load_avg(), session_s=cfg.session_s, reference_s=ref["reference_sim_s"],
                profile_periods=prof.periods, elf=str(cfg.elf), baud=cfg.baud, rate_hz=cfg.rate_hz,
                git_revision=git_revision(),
                host=platform.node(), python=platform.python_version(), machine=platform.machine(),
                date=time.strftime("%Y-%m-%dT%H:%M:%S%z"), bench_wall_s=time.perf_counter() - t_start)
    return BenchResult(figs, float_ops, meta, notes, hot, hot_busiest)


def _robot_figures(cfg: BenchConfig, fig, notes: list[str]) -> None:
    """The robot board's encoder interrupts under the bridge's pins (hil.bench.robot_isr; with --pins), when built."""
    from hil.paths import ROBOT_ELF

    if not ROBOT_ELF.exists():
        notes.append(f"robot board figures not measured: {ROBOT_ELF} is missing (make build)")
        return
    from hil.bench.robot_isr import measure_robot_isr

    _step(cfg, "robot board: encoder interrupts on the bridge's pins")
    r = measure_robot_isr(ROBOT_ELF)
    how = ("python -m hil.bench.robot_isr: the robot ELF on the bridge's pins, awake cycles with edges less "
           "the same span without (simavr enters interrupts in 0 cycles, the chip in 5-10)")
    fig("robot_enc_edge_a_cycles", "robot: awake cycles per encoder A edge (INT2-5)", r["robot_enc_edge_a_cycles"],
        "cycles", how, None, LOWER, "robot")
    fig("robot_enc_edge_b_cycles", "robot: awake cycles per encoder B edge (PCINT0)", r["robot_enc_edge_b_cycles"],
        "cycles", how, None, LOWER, "robot")
    fig("robot_enc_cpu_at_top", "robot: CPU share of the encoders at 100 rpm on four wheels",
        r["robot_enc_cpu_at_top"], "fraction", f"{r['robot_top_edges_per_s']:.0f} edges/s x mean cycles per edge "
        "/ 16 MHz", None, LOWER, "robot")
    for n in (1, 4):
        fig(f"robot_enc_lossless_rate_{n}", f"robot: highest edge rate per wheel without a lost count ({n} wheel"
            f"{'s' if n > 1 else ''}, edges in phase)", r[f"robot_enc_lossless_rate_{n}"], "edges/s",
            f"spacings down to the first loss (robot_enc_lost or a count off), first loss at "
            f"{r[f'robot_enc_loss_rate_{n}'] or 0:.0f} edges/s", r["robot_top_edges_per_s"] / 4, HIGHER, "robot")
    where = f"longest from flash 0x{r['robot_irq_off_top_pc']:x}"
    for key, load in (("idle", "no edges"), ("top", "four wheels at 100 rpm")):
        fig(f"robot_irq_off_{key}_cycles", f"robot: worst-case interrupt latency, {load} (longest interrupts-off "
            "stretch)", r[f"robot_irq_off_{key}_cycles"], "cycles",
            f"the bridge's --irq-off over 0.5 s after board_init, no link traffic; {where} (+5 entry on the chip)",
            None, LOWER, "robot")


def _load_avg() -> float | None:
    """The machine's 1-minute load average at the end (wall figures drop when others share the CPU)."""
    try:
        import os

        return round(os.getloadavg()[0], 2)
    except (OSError, AttributeError):
        return None


def busiest_period(prof: ReplayProfile) -> int:
    """Index of the period with the most awake cycles (the last, cut short by the replay's end, left out)."""
    busy = prof.busy_cycles[:-1] or prof.busy_cycles
    return max(range(len(busy)), key=busy.__getitem__)


def busiest_hotspots(rec_path: Path, elf: Path, k: int, tmp: Path, top: int) -> HotProfile:
    """Where period k's awake cycles go: the address profiles of replays that stop at its start and at its end,
    subtracted (the firmware is deterministic, so both replays agree up to period k)."""
    before, after = tmp / "pc-before.txt", tmp / "pc-after.txt"
    profile_recording(rec_path, elf, k, pc_profile=before)
    profile_recording(rec_path, elf, k + 1, pc_profile=after)
    return period_hotspots(before, after, elf, top)


def _cycle_figures(fig, prof: ReplayProfile, recorded: dict, notes: list[str], rate_hz: float = RATE_HZ) -> None:
    how = (f"HIL_ACTUATOR.step_cycles / HIL_TELEMETRY.loop_cycles of {prof.periods} periods, replayed from the "
           f"recorded session into simavr (exact; {100 * prof.identical_step_fraction:.0f} % of step_cycles "
           "identical to the session's)")
    for name, values in (("step", prof.step_cycles), ("loop", prof.loop_cycles)):
        for stat, fn in (("min", min), ("median", measure.median), ("max", max)):
            fig(f"{name}_cycles_{stat}", f"{'controller step' if name == 'step' else 'whole loop iteration'} "
                f"cycles, {stat}", fn(values) if values else None, "cycles", how, None, LOWER, "cycles")
    costs = op_costs(prof.median_calls(), prof.median_op_cycles())
    floor = step_floor(costs)
    step_med = measure.median(prof.step_cycles)
    counts_how = ("dynamic count through the bridge (--count-calls: entries into every soft-float routine, "
                  "top-level calls only), median per control period")
    fig("float_calls_per_step", "soft-float calls per period", measure.median(prof.total_calls()), "calls",
        counts_how, None, LOWER, "cycles")
    fig("step_cycles_floor", "floor: float calls x cost per call", floor, "cycles",
        "sum over operations of median calls x their measured cycles per call in this build", None, LOWER, "cycles")
    fig("float_cycles_avr_libc", "the same calls at avr-libc's cost", avr_libc_floor(costs), "cycles",
        "median calls x toolchain.md's avr-libc cost (add/sub 129, mul 140, div 484, sqrt 487, sin/cos 1800, "
        "atan2 2900; others as measured): what boards/avr/fast_float.S saves", None, LOWER, "cycles")
    fig("step_floor_ratio", "step median / floor", step_med / floor if floor and step_med else None, "x",
        "1 = nothing but float arithmetic; the rest is loads, stores, branches, calls", None, LOWER, "cycles")
    measured_float = sum(prof.median_op_cycles().values())
    fig("float_cycles_per_step", "cycles inside soft-float routines", measured_float, "cycles",
        "measured by the bridge: entry to return of each counted call, median per period", None, LOWER, "cycles")
    busy = measure.median(prof.busy_cycles)
    fig("busy_cycles_per_step", "CPU awake per period (loop + interrupts)", busy, "cycles",
        "emulated cycles minus cycles asleep between sensor frames (bridge sleep counter), median", None, LOWER,
        "cycles")
    period_cycles = F_CPU_HZ / rate_hz
    fig("cpu_load", f"CPU load at {rate_hz:g} Hz", busy / period_cycles if busy else None, "fraction",
        f"busy cycles per period (median) / {period_cycles:.0f}", 0.25 if rate_hz == RATE_HZ else 1.0, LOWER, "cycles")
    fig("busy_cycles_mean_per_step", "CPU awake per period, mean", measure.mean(prof.busy_cycles), "cycles",
        "the same, mean over the periods (telemetry and HIL_RANGES periods weigh in)", None, LOWER, "cycles")
    busiest = max(prof.busy_cycles[:-1] or prof.busy_cycles) if prof.busy_cycles else None
    target_cycles = F_CPU_HZ / TARGET_RATE_HZ
    fig("busy_cycles_busiest", "CPU awake in the busiest period", busiest, "cycles",
        f"the largest of the same, the replay's last period left out (telemetry, HIL_RANGES, heartbeats); target: "
        f"a {TARGET_RATE_HZ:g} Hz period ({target_cycles:.0f} cycles)", target_cycles, LOWER, "cycles")
    fig("replay_identical_fraction", "replay reproduces the session", prof.identical_step_fraction, "fraction",
        "replayed step_cycles equal to the recorded ones, step by step", None, HIGHER, "cycles")
    if prof.identical_step_fraction < 1.0:
        notes.append("the replay's step cycles differ from the session's: cycle figures are from the replay")
    if recorded.get("step_cycles_median") is not None:
        fig("session_step_cycles_median", "controller step cycles in the session itself",
            recorded["step_cycles_median"], "cycles", "hil.session timing figures (HIL_ACTUATOR.step_cycles)",
            None, LOWER, "cycles")


def _memory_figures(fig, sizes: dict, recorded: dict, prof: ReplayProfile) -> None:
    fig("flash_bytes", "flash (.text + .data)", sizes["flash_bytes"], "B", "avr-size -A on the ELF",
        FLASH_USABLE, LOWER, "memory")
    fig("sram_static_bytes", "static SRAM (.data + .bss + .noinit)", sizes["sram_static_bytes"], "B",
        "avr-size -A on the ELF (budget of hil/tolerances.toml [resources], firmware/Makefile 'sizes')", SRAM_STATIC_BUDGET, LOWER, "memory")
    fw_stack = recorded.get("stack_high_water_bytes") or None
    fig("stack_high_water_bytes", "stack high-water mark (firmware)", fw_stack, "B",
        "largest HIL_TELEMETRY.stack_high_water of the recorded session (the firmware's own paint check)",
        None, LOWER, "memory")
    fig("stack_high_water_painted_bytes", "stack high-water mark (painted from outside)",
        prof.stack_high_water_bytes or None, "B",
        "bridge paints __heap_start..RAMEND before boot, reads it back after the replay", None, LOWER, "memory")
    stack = max(fw_stack or 0, prof.stack_high_water_bytes)
    fig("sram_free_bytes", "SRAM never touched", measure.SRAM_BYTES - sizes["sram_static_bytes"] - stack, "B",
        "8192 - static SRAM - stack high-water", 0, HIGHER, "memory")


def _link_figures(fig, prof: ReplayProfile, recorded: dict, baud: int, rate_hz: float = RATE_HZ) -> None:
    tx = measure.median(prof.tx_bytes) if prof.tx_bytes else recorded["bytes_tx"] / max(1, recorded["steps"])
    rx = measure.median(prof.rx_bytes) if prof.rx_bytes else recorded["bytes_rx"] / max(1, recorded["steps"])
    mean_tx = sum(prof.tx_bytes) / len(prof.tx_bytes) if prof.tx_bytes else tx
    mean_rx = sum(prof.rx_bytes) / len(prof.rx_bytes) if prof.rx_bytes else rx
    link = measure.link_budget(mean_tx, mean_rx, 1, rate_hz, baud)
    how_bytes = (f"bytes between consecutive sensor frames in the replay of a {rate_hz:g} Hz session, mean (includes "
                 "HIL_RANGES at their fixed ping rate, telemetry, heartbeats)")
    fig("link_bytes_per_step_tx", "link rig -> firmware per step", link["link_bytes_per_step_tx"], "B", how_bytes,
        None, LOWER, "link")
    fig("link_bytes_per_step_rx", "link firmware -> rig per step", link["link_bytes_per_step_rx"], "B", how_bytes,
        None, LOWER, "link")
    fig("link_utilization", f"link utilisation at {rate_hz:g} Hz, {baud} baud (busier way)", link["link_utilization"],
        "fraction", f"bytes per step x 10 bits x {rate_hz:g} Hz / {baud} baud (hardware framing 8N1)", 1.0, LOWER, "link")
    for b in LINK_BAUDS:
        at = measure.link_budget(mean_tx, mean_rx, 1, rate_hz, b)
        fig(f"link_utilization_{b}", f"link utilisation at {rate_hz:g} Hz, {b} baud", at["link_utilization"],
            "fraction", f"the same bytes per step x 10 bits x {rate_hz:g} Hz / {b} baud", 1.0, LOWER, "link")
    fig("link_rate_limit_hz", "control rate the link sustains", link["link_rate_limit_hz"], "Hz",
        f"{baud} / 10 / bytes per step of the busier way", None, HIGHER, "link")
    loop_max = max(prof.loop_cycles) if prof.loop_cycles else recorded.get("loop_cycles_max")
    busy_max = max(prof.busy_cycles[:-1] or prof.busy_cycles) if prof.busy_cycles else None
    cpu = measure.cpu_rate_limits(loop_max, busy_max, F_CPU_HZ)
    fig("cpu_rate_limit_loop_hz", "control rate the CPU sustains (loop cycles)", cpu["cpu_rate_limit_loop_hz"], "Hz",
        "16 MHz / largest HIL_TELEMETRY.loop_cycles", None, HIGHER, "link")
    fig("cpu_rate_limit_busy_hz", "control rate the CPU sustains (all awake cycles)", cpu["cpu_rate_limit_busy_hz"],
        "Hz", "16 MHz / largest busy cycles per period (loop + RX/TX interrupts)", None, HIGHER, "link")
    fig("cpu_rate_limit_hz", "CPU-limited rate", cpu["cpu_rate_limit_hz"], "Hz", "the smaller of the two", None,
        HIGHER, "link")
    busy_mean = measure.mean(prof.busy_cycles)
    fig("cpu_rate_limit_mean_hz", "control rate the CPU sustains on average", F_CPU_HZ / busy_mean if busy_mean else None,
        "Hz", "16 MHz / mean busy cycles per period; above the largest-period rate a heavy period (telemetry) "
        "ends past the next frame, whose bytes wait in the RX ring (not used for max_rate_hz)", None, HIGHER, "link")
    parts = [v for v in (link["link_rate_limit_hz"], cpu["cpu_rate_limit_hz"]) if v]
    fig("max_rate_hz", "highest sustainable control rate", min(parts) if parts else None, "Hz",
        f"min(link-limited, CPU-limited: the busiest period); measured at {rate_hz:g} Hz, {baud} baud",
        TARGET_RATE_HZ if baud >= 1000000 else RATE_HZ, HIGHER, "link")
