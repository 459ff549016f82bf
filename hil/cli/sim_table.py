"""`hil sim --table`: the per-configuration results table of a profile (README "Results"), from the float64
reference in the loop: every scenario x H2/AH2 x no uncertainty/20 %, one markdown row each."""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from typing import Optional, Sequence

from plant.params import ControllerParams
from plant.scenarios import NAMES
from plant.world import WorldConfig

UNCERTAINTIES = (0.0, 0.2)
CONTROLLERS = ("h2", "ah2")
# (header, unit) of each column after the configuration's own
COLUMNS = (("RMS err", "mm"), ("max err", "mm"), ("final err", "mm"), ("RMS est err", "mm"), ("RMS odo err", "mm"),
           ("RMS heading err", "deg"), ("energy", "N^2 m^2 s"), ("electrical", "J"), ("saturated", "s"), ("slip", "m"))


def configs(profile: str, seed: int, robot_toml: Optional[str] = None, scenarios: Sequence[str] = NAMES,
            duration_s: Optional[float] = None) -> list:
    """The WorldConfigs of one table, in row order (whole trajectories unless duration_s)."""
    return [WorldConfig(scenario=s, controller=c, uncertainty=u, seed=seed, profile=profile, robot_toml=robot_toml,
                        duration_s=duration_s)
            for s in scenarios for c in CONTROLLERS for u in UNCERTAINTIES]


def row_figures(cfg: WorldConfig, params: Optional[ControllerParams] = None) -> dict:
    """One run's figures for the table (what `hil sim --json` prints, plus the saturated time of either profile)."""
    from plant.reference.pipeline import STATUS_DUTY_SATURATED, STATUS_SATURATED
    from plant.sim import run_closed_loop

    res = run_closed_loop(cfg, params or ControllerParams.from_toml())
    m = dict(res.metrics)
    bit = STATUS_DUTY_SATURATED if cfg.profile == "robot" else STATUS_SATURATED
    dt = 1.0 / cfg.control_rate_hz
    m["saturated_s"] = float(((res.status & bit) != 0).sum()) * dt
    return m


def _cell(v) -> str:
    """Three significant digits (whole numbers from 1000 on); '-' for a figure the profile does not have."""
    if v is None:
        return "-"
    if not math.isfinite(v):
        return str(v)
    return f"{v:.0f}" if abs(v) >= 1000 else f"{v:.3g}"


def format_rows(cfgs: Sequence[WorldConfig], figures: Sequence[dict]) -> str:
    """The markdown table of the runs."""
    head = "| scenario | ctrl | unc. | " + " | ".join(f"{h} ({u})" for h, u in COLUMNS) + " |"
    lines = [head, "|" + "---|" * (3 + len(COLUMNS))]
    for cfg, m in zip(cfgs, figures):
        mm = [1000.0 * m[k] for k in ("rms_position_error_m", "max_position_error_m", "final_position_error_m",
                                        "rms_est_error_m", "rms_odometry_error_m")]
        vals = (*mm, m["rms_heading_error_deg"], m["energy_tau2"], m.get("electrical_energy_j"), m["saturated_s"],
                m.get("slip_m"))
        lines.append(f"| {cfg.scenario} | {cfg.controller.upper()} | {cfg.uncertainty:.0%} | "
                     + " | ".join(_cell(v) for v in vals) + " |")
    return "\n".join(lines)


def table(profile: str, seed: int = 0, robot_toml: Optional[str] = None, jobs: int = 1,
          scenarios: Sequence[str] = NAMES, duration_s: Optional[float] = None) -> str:
    """Run the table's configurations (on `jobs` processes) and return it as markdown, with a title line."""
    cfgs = configs(profile, seed, robot_toml, scenarios, duration_s)
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            figures = list(pool.map(row_figures, cfgs))
    else:
        figures = [row_figures(c) for c in cfgs]
    span = "whole trajectories" if duration_s is None else f"the first {duration_s:g} s"
    cmd = f"hil sim --table --profile {profile} --seed {seed}" + ("" if duration_s is None else f" --duration {duration_s:g}")
    title = f"Profile {profile}, seed {seed}, {span}, the float64 reference in the loop (`{cmd}`):"
    return title + "\n\n" + format_rows(cfgs, figures)
