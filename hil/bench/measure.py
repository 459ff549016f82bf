"""The individual measurements of ``hil bench``, each returning plain figures (dict of numbers).

Every function runs the real thing: the float64 closed loop, simavr sessions, avr-size on the
ELF, the MCAP writer and reader on real files.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from hil.bench.errors import BenchError
from hil.elf import avr_sizes

SRAM_BYTES = 8192          # ATmega2560
FLASH_BYTES = 262144


def reference_speed(duration_s: float | None, seed: int = 1) -> dict:
    """Float64 reference closed loop on rect at 100 Hz: simulated seconds per wall second."""
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop
    from plant.world import WorldConfig

    cfg = WorldConfig(scenario="rect", controller="ah2", uncertainty=0.2, variation="const", seed=seed,
                      control_rate_hz=100.0, duration_s=duration_s)
    t0 = time.perf_counter()
    result = run_closed_loop(cfg, ControllerParams.from_toml())
    wall = time.perf_counter() - t0
    sim_s = float(result.metrics["sim_s"])
    return {"reference_sim_s": sim_s, "reference_wall_s": wall, "reference_sim_speed": sim_s / wall,
            "reference_steps": len(result.t)}


def sim_session(duration_s: float, record: Path | None, elf: Path | None, baud: int, rate_hz: float = 100.0) -> dict:
    """One lockstep rect session of the AVR build under simavr at ``rate_hz``; the session's flat figures."""
    from hil.session import Session, SessionConfig

    cfg = SessionConfig(target="sim", scenario="rect", controller="ah2", duration_s=duration_s, record=record,
                        elf=elf, baud=baud, rate_hz=rate_hz, profile="paper")
    result = Session(cfg).run()
    flat = result.flat()
    if not result.ok:
        raise BenchError(f"the benchmark session failed: {'; '.join(result.events[-3:])}",
                         "run 'hil run --target sim' to see why")
    return flat


def elf_sizes(elf: Path) -> dict:
    """Flash and static SRAM of the AVR ELF (hil.elf.avr_sizes)."""
    return avr_sizes(elf)


def link_budget(bytes_tx: int, bytes_rx: int, steps: int, rate_hz: float, baud: int,
                bits_per_byte: int = 10) -> dict:
    """Bytes per step each way, utilisation at ``baud`` on hardware (10 bits a byte) and the
    highest control rate the link sustains (the busier direction fills the line)."""
    if steps <= 0 or baud <= 0 or rate_hz <= 0:
        raise BenchError(f"link budget needs steps, baud and rate > 0 (got {steps}, {baud}, {rate_hz})",
                         "run a session of at least one step")
    per_tx, per_rx = bytes_tx / steps, bytes_rx / steps
    util_tx = per_tx * bits_per_byte * rate_hz / baud
    util_rx = per_rx * bits_per_byte * rate_hz / baud
    return {"link_bytes_per_step_tx": per_tx, "link_bytes_per_step_rx": per_rx,
            "link_utilization_tx": util_tx, "link_utilization_rx": util_rx,
            "link_utilization": max(util_tx, util_rx),
            "link_rate_limit_hz": baud / bits_per_byte / max(per_tx, per_rx)}


def cpu_rate_limits(loop_cycles_max: float | None, busy_cycles_per_step: float | None, cycle_hz: float) -> dict:
    """Highest control rate the CPU sustains: from the longest loop iteration, and from all
    cycles awake per period (loop + RX/TX interrupts); the smaller is the limit."""
    out: dict = {"cpu_rate_limit_loop_hz": cycle_hz / loop_cycles_max if loop_cycles_max else None,
                 "cpu_rate_limit_busy_hz": cycle_hz / busy_cycles_per_step if busy_cycles_per_step else None}
    parts = [v for v in out.values() if v]
    out["cpu_rate_limit_hz"] = min(parts) if parts else None
    return out


def mcap_write(n: int) -> dict:
    """The recorder's write and read throughput on a realistic mix of small messages."""
    from hil.bench.recording import measure

    m = measure(n=n)
    return {"mcap_write_msgs_per_s": float(m["write_msgs_per_s"]), "mcap_read_msgs_per_s": float(m["read_msgs_per_s"]),
            "mcap_bench_messages": m["messages"]}


def recording_read(path: Path) -> dict:
    """Open a real session recording and decode every message (JSON and raw link records)."""
    from hil.record import open_recording

    t0 = time.perf_counter()
    rec = open_recording(path)
    n = sum(1 for _ in rec.iter_messages())
    wall = time.perf_counter() - t0
    return {"replay_msgs_per_s": n / wall, "replay_messages": n, "recording_bytes": Path(path).stat().st_size}


def check_throughput(path: Path) -> dict:
    """``hil check`` on a recording, timed in-process; empty if hil.check is not there or fails."""
    try:
        from hil.check import CheckConfig, clear_cache, run_check
    except ImportError as exc:
        return {"check_note": f"hil check unavailable: {exc}"}
    from hil.record import open_recording

    n = open_recording(path).message_count
    clear_cache()  # a repeat (--repeat) must read and decode the file again, not time the cache
    t0 = time.perf_counter()
    try:
        report = run_check(CheckConfig(file=path))
    except Exception as exc:  # another engineer's work in progress must not break the bench
        return {"check_note": f"hil check failed: {type(exc).__name__}: {exc}"}
    wall = time.perf_counter() - t0
    return {"check_wall_s": wall, "check_msgs_per_s": n / wall,
            "check_exit_code": getattr(report, "exit_code", None)}


def median(values) -> float | None:
    """Median of a sequence, None if empty."""
    values = list(values)
    return float(statistics.median(values)) if values else None


def mean(values) -> float | None:
    """Mean of a sequence, None if empty."""
    values = list(values)
    return sum(values) / len(values) if values else None
