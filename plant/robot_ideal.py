"""The robot profile's non-idealities, each with its own switch, and the ideal limit they reduce to (issue 28 item 5).

One list (NONIDEALITIES) names them; `--ideal` (hil sim, hil run) takes a comma list of names, `all`, or
`all,-NAME` (everything ideal but NAME), so the effect of one can be measured alone. With every switch on
(ideal) the robot profile runs the paper profile's closed loop on Table 6's body: tests/plant/test_robot_ideal.py.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Iterable

from .errors import ConfigError

#: name -> what switching it off (ideal) replaces; the order is the order recorded
NONIDEALITIES: dict[str, str] = {
    "motor": "a torque source (the commanded wheel torques, clipped at the paper's tau_max) instead of gearmotor, "
             "L298 driver and battery",
    "traction": "infinite traction: the wheels roll without slip (the paper's tied equations, plant.dynamics) "
                "instead of the mu N contact",
    "friction": "the paper's smoothed Coulomb friction (RobotParams.fric) instead of the gearbox's Coulomb, "
                "viscous and stiction",
    "rotor": "no rotor inertia (the gearmotors' reflected J_rotor N^2 = 0)",
    "sensors": "the paper profile's sensors (plant.sensors: its encoders, IMU and rangers) instead of the parts'",
    "gains": "the paper's gains: of [profiles.robot] only the body (R_WHEEL, D_CENTER, PHI, M_WHEEL, I_WHEEL, "
             "LAM0_*) is set, not its tuning (BETA, anti-windup, fusion, walls, FRIC)",
}
#: the [profiles.robot] keys that describe the body (kept when the gains are the paper's)
BODY_PARAM_KEYS = ("R_WHEEL", "D_CENTER", "PHI", "M_WHEEL", "I_WHEEL", "LAM0_1", "LAM0_2", "LAM0_3")
IDEAL_HELP = ("switch the robot profile's non-idealities off: a comma list of " + ", ".join(NONIDEALITIES)
              + "; 'all' (the default when given bare) or 'all,-NAME' for all but NAME")


def parse_ideal(text: str | None) -> tuple[str, ...]:
    """The switches a --ideal value names, in NONIDEALITIES order ('', 'none' or None: none; 'all'; 'all,-traction')."""
    if text is None or str(text).strip() == "none":
        return ()
    chosen: set[str] = set()
    for item in (t.strip() for t in str(text).split(",")):
        if not item:
            continue
        if item == "all":
            chosen.update(NONIDEALITIES)
        elif item.startswith("-") and item[1:] in NONIDEALITIES:
            chosen.discard(item[1:])
        elif item in NONIDEALITIES:
            chosen.add(item)
        else:
            raise ConfigError(f"--ideal {text!r}: unknown non-ideality {item!r}; use all or a comma list of "
                              f"{', '.join(NONIDEALITIES)} (e.g. all,-traction)")
    return normalize(chosen)


def normalize(names: Iterable[str]) -> tuple[str, ...]:
    """Names checked and put in NONIDEALITIES order (ConfigError for an unknown one)."""
    names = set(names)
    unknown = sorted(names - set(NONIDEALITIES))
    if unknown:
        raise ConfigError(f"unknown non-ideality {unknown[0]!r}; use {', '.join(NONIDEALITIES)}")
    return tuple(n for n in NONIDEALITIES if n in names)


def ideal_text(ideal: Iterable[str]) -> str:
    """How a recording and --json name what was ideal: 'none', 'all' or the comma list."""
    ideal = normalize(ideal)
    if not ideal:
        return "none"
    return "all" if len(ideal) == len(NONIDEALITIES) else ",".join(ideal)


def ideal_profile(prof, ideal: tuple[str, ...]):
    """The RobotProfile with the switched-off parts changed in place of their models (rotor: no rotor inertia)."""
    if "rotor" in ideal:
        prof = prof.replace(motor=dataclasses.replace(prof.motor, rotor_inertia_kgm2=0.0))
    return prof


def ideal_physics_rate(prof, params, ideal: tuple[str, ...], control_rate_hz: float) -> float:
    """The slipping-wheel integrator's rate: the profile's, raised to a whole multiple of the control rate that
    resolves the contact's stiffest mode when the rotor inertia is off (500 Hz is too slow for it)."""
    from .robot_plant import MAX_LAMBDA_H, BodyCoeffs, stiffest_mode

    rate = prof.physics.rate_hz
    if "rotor" not in ideal:
        return rate
    need = stiffest_mode(BodyCoeffs(params, prof), prof) / MAX_LAMBDA_H
    return max(rate, math.ceil(need / control_rate_hz) * control_rate_hz)


def ideal_controller_values(values: dict, ideal: tuple[str, ...]) -> dict:
    """[profiles.robot]'s values for the board with the gains switch: only the body's when they are the paper's."""
    if "gains" not in ideal:
        return values
    return {k: v for k, v in values.items() if k in BODY_PARAM_KEYS}
