"""Runs every benchmark in order and turns the measurements into ``Figure`` rows."""

from __future__ import annotations

import dataclasses
import platform
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from hil.bench import measure
from hil.bench.figures import HIGHER, INFO, LOWER, Figure
from hil.bench.floatops import avr_libc_floor, op_costs, step_floor
from hil.bench.hotspots import HotProfile, hotspots
from hil.bench.profile import ReplayProfile, profile_recording
from hil.params import DEFAULT_BAUD, F_CPU_HZ
from hil.paths import FIRMWARE_ELF

RATE_HZ = 100.0
SRAM_STATIC_BUDGET = 4096             # firmware/Makefile 'sizes' budget
FLASH_USABLE = 262144 - 8192          # 256 KiB minus the 8 KiB Mega bootloader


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
    repeat: int = 1                       # wall-timed parts run this often; the best run is kept
    hot: int = 0                          # > 0: also profile awake cycles by address, this many top rows
    campaign: bool = False                # also the campaign throughput (batched reference, 1 and 2 workers)
    progress: Callable[[str], None] | None = None

    def resolved(self) -> "BenchConfig":
        q = self.quick
        return BenchConfig(
            quick=q, session_s=self.session_s or (1.0 if q else 25.0),
            reference_s=self.reference_s if self.reference_s is not None else (5.0 if q else None),
            profile_periods=self.profile_periods if self.profile_periods is not None else (50 if q else None),
            mcap_messages=self.mcap_messages or (2000 if q else 50000), elf=Path(self.elf), baud=self.baud,
            repeat=max(1, self.repeat), hot=max(0, self.hot), campaign=self.campaign, progress=self.progress)


@dataclass
class BenchResult:
    """All figures, the per-operation float cost rows, and facts about the run."""

    figures: list[Figure]
    float_ops: list[dict]
    meta: dict
    notes: list[str] = field(default_factory=list)
    hot: HotProfile | None = None        # --hot: where the awake cycles go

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
    plain = best_of(cfg.repeat, lambda: measure.sim_session(cfg.session_s, None, cfg.elf, cfg.baud), "rtf")
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as tmp:
        rec_path = Path(tmp) / "bench-session.mcap"
        _step(cfg, f"simavr session, {cfg.session_s:g} s, recording")
        recorded = best_of(cfg.repeat, lambda: measure.sim_session(cfg.session_s, rec_path, cfg.elf, cfg.baud), "rtf")
        for key, flat, what in (("sim_session_rtf", plain, "no recording"),
                                ("sim_session_rtf_recorded", recorded, "recording to MCAP")):
            fig(key, f"HIL session under simavr, {what}", flat["rtf"], "x real time",
                f"hil.session.Session, --target sim rect AH2, lockstep 100 Hz, {flat['sim_s']:g} s in "
                f"{flat['wall_s']:.2f} s wall", 20.0, HIGHER, "speed")
        _step(cfg, "replaying the recording with soft-float calls counted")
        pc_file = Path(tmp) / "pc-profile.txt" if cfg.hot else None
        prof = profile_recording(rec_path, cfg.elf, cfg.profile_periods, pc_profile=pc_file)
        hot = hotspots(pc_file, cfg.elf, prof.periods, cfg.hot) if pc_file is not None else None
        _step(cfg, "reading the recording back")
        read = best_of(cfg.repeat, lambda: measure.recording_read(rec_path), "replay_msgs_per_s")
        _step(cfg, "hil check on the recording")
        check = best_of(cfg.repeat, lambda: measure.check_throughput(rec_path), "check_msgs_per_s")

    _cycle_figures(fig, prof, recorded, notes)
    _memory_figures(fig, measure.elf_sizes(cfg.elf), recorded, prof)
    _link_figures(fig, prof, recorded, cfg.baud)

    if cfg.campaign:
        from . import campaign_throughput

        _step(cfg, "campaign throughput (reference target)")
        ct = campaign_throughput.measure(duration_s=5.0 if cfg.quick else 60.0, runs=20 if cfg.quick else 1000,
                                         big_n=100 if cfg.quick else 1000, rounds=1 if cfg.quick else 2)
        big = 100 if cfg.quick else 1000
        for key, label, unit in campaign_throughput.LABELS[:5] + (
                (f"batched_n{big}", f"batched reference, N = {big}", "sim-s/wall-s"),) + campaign_throughput.LABELS[5:]:
            how = (f"python -m hil.bench.campaign_throughput: rect runs of {ct['duration_s']:g} s, campaigns of "
                   f"{ct['campaign_runs']} runs, {ct['cores']} cores, numba {ct['numba_threads']} threads, "
                   f"load {ct['load_' + key]:.2f}")
            name = key if key.startswith(("campaign", "workers")) else f"campaign_{key}"
            fig(name, label, ct[key], "s" if unit == "s" else "sim s / wall s", how,
                15000.0 if key == "campaign_2_workers" else None, LOWER if unit == "s" else HIGHER, "campaign")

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
                profile_periods=prof.periods, elf=str(cfg.elf), baud=cfg.baud, git_revision=git_revision(),
                host=platform.node(), python=platform.python_version(), machine=platform.machine(),
                date=time.strftime("%Y-%m-%dT%H:%M:%S%z"), bench_wall_s=time.perf_counter() - t_start)
    return BenchResult(figs, float_ops, meta, notes, hot)


def _load_avg() -> float | None:
    """The machine's 1-minute load average at the end (wall figures drop when others share the CPU)."""
    try:
        import os

        return round(os.getloadavg()[0], 2)
    except (OSError, AttributeError):
        return None


def _cycle_figures(fig, prof: ReplayProfile, recorded: dict, notes: list[str]) -> None:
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
    fig("cpu_load", "CPU load at 100 Hz", busy / (F_CPU_HZ / RATE_HZ) if busy else None, "fraction",
        "busy cycles per period / 160000", 1.0, LOWER, "cycles")
    fig("busy_cycles_mean_per_step", "CPU awake per period, mean", measure.mean(prof.busy_cycles), "cycles",
        "the same, mean over the periods (telemetry and HIL_RANGES periods weigh in)", None, LOWER, "cycles")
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
        "avr-size -A on the ELF (budget of firmware/Makefile 'sizes')", SRAM_STATIC_BUDGET, LOWER, "memory")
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


def _link_figures(fig, prof: ReplayProfile, recorded: dict, baud: int) -> None:
    tx = measure.median(prof.tx_bytes) if prof.tx_bytes else recorded["bytes_tx"] / max(1, recorded["steps"])
    rx = measure.median(prof.rx_bytes) if prof.rx_bytes else recorded["bytes_rx"] / max(1, recorded["steps"])
    mean_tx = sum(prof.tx_bytes) / len(prof.tx_bytes) if prof.tx_bytes else tx
    mean_rx = sum(prof.rx_bytes) / len(prof.rx_bytes) if prof.rx_bytes else rx
    link = measure.link_budget(mean_tx, mean_rx, 1, RATE_HZ, baud)
    how_bytes = "bytes between consecutive sensor frames in the replay, mean (includes HIL_RANGES, telemetry, heartbeats)"
    fig("link_bytes_per_step_tx", "link rig -> firmware per step", link["link_bytes_per_step_tx"], "B", how_bytes,
        None, LOWER, "link")
    fig("link_bytes_per_step_rx", "link firmware -> rig per step", link["link_bytes_per_step_rx"], "B", how_bytes,
        None, LOWER, "link")
    fig("link_utilization", "link utilisation at 100 Hz (busier way)", link["link_utilization"], "fraction",
        f"bytes per step x 10 bits x 100 Hz / {baud} baud (hardware framing 8N1)", 1.0, LOWER, "link")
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
        "min(link-limited, CPU-limited); the configured rate is 100 Hz", RATE_HZ, HIGHER, "link")
