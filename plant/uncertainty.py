"""True robot parameters versus the controller's nominal ones: none, constant offset,
payload step at a time T, or sinusoidal variation, on m_p, l and I_p (the paper's 20 %)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError
from .params import RobotParams

VARIATIONS = ("none", "const", "step", "sin")


@dataclass(frozen=True)
class UncertaintyConfig:
    """How the true m_p, l, I_p differ from nominal.

    const: x_true = x_nom (1 + fraction * sign_x), signs +1 (heavier, COM further out) unless
    random_signs, then drawn from the seed. sin: x_nom (1 + fraction sin(2 pi t / period_x + phase_x)),
    periods in [period_s, 2 period_s) and phases drawn from the seed. step: a payload of payload_kg
    (a 0.3 m square box centred at body (payload_offset, payload_offset)) is added at step_time_s.
    """

    fraction: float = 0.2
    variation: str = "const"
    seed: int = 0
    random_signs: bool = False
    period_s: float = 40.0
    step_time_s: float = 10.0
    payload_kg: float = 3.0
    payload_offset_m: float = 0.02
    payload_side_m: float = 0.3

    def __post_init__(self) -> None:
        if self.variation not in VARIATIONS:
            raise ConfigError(f"unknown variation {self.variation!r}; use one of {', '.join(VARIATIONS)}")
        if not 0.0 <= self.fraction < 1.0:
            raise ConfigError(f"uncertainty fraction {self.fraction!r} must be in [0, 1); e.g. 0.2 for 20 %")
        if self.period_s <= 0.0:
            raise ConfigError(f"period_s={self.period_s!r} must be > 0")
        if self.payload_kg < 0.0:
            raise ConfigError(f"payload_kg={self.payload_kg!r} must be >= 0")


@dataclass(frozen=True)
class UncertaintyModel:
    """A seeded realisation of an UncertaintyConfig around a nominal RobotParams."""

    nominal: RobotParams
    config: UncertaintyConfig
    signs: tuple = field(init=False)
    periods: tuple = field(init=False)
    phases: tuple = field(init=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.config.seed)
        signs = tuple(float(x) for x in rng.choice([-1.0, 1.0], size=3)) if self.config.random_signs else (1.0, 1.0, 1.0)
        periods = tuple(float(x) for x in self.config.period_s * (1.0 + rng.random(3)))
        phases = tuple(float(x) for x in 2.0 * math.pi * rng.random(3))
        object.__setattr__(self, "signs", signs)
        object.__setattr__(self, "periods", periods)
        object.__setattr__(self, "phases", phases)

    def true_params(self, t: float) -> RobotParams:
        """The true robot at time t (s)."""
        return true_params(t, self)

    @property
    def time_varying(self) -> bool:
        """True when true_params depends on t."""
        return self.config.variation in ("sin", "step")


def _with_payload(p: RobotParams, m: float, off: float, side: float) -> RobotParams:
    """Add a box payload of mass m whose centre sits at body (off, off): new m_p, l, I_p about the new COM."""
    if m <= 0.0:
        return p
    mt = p.m_p + m
    l_new = (p.m_p * p.l + m * off) / mt
    # inertia about the new COM at (l_new, l_new): parallel-axis for both bodies
    i_plat = p.I_p + p.m_p * 2.0 * (p.l - l_new) ** 2
    i_load = m * side ** 2 / 6.0 + m * 2.0 * (off - l_new) ** 2
    return p.replace(m_p=mt, l=l_new, I_p=i_plat + i_load)


def true_params(t: float, model: UncertaintyModel) -> RobotParams:
    """Pure function: the true RobotParams at time t under the model's variation."""
    cfg, nom = model.config, model.nominal
    u = cfg.fraction
    if cfg.variation == "none" or (u == 0.0 and cfg.variation in ("const", "sin")):
        return nom
    if cfg.variation == "const":
        g = model.signs
        return nom.replace(m_p=nom.m_p * (1 + u * g[0]), l=nom.l * (1 + u * g[1]), I_p=nom.I_p * (1 + u * g[2]))
    if cfg.variation == "sin":
        f = [1.0 + u * math.sin(2 * math.pi * t / model.periods[i] + model.phases[i]) for i in range(3)]
        return nom.replace(m_p=nom.m_p * f[0], l=nom.l * f[1], I_p=nom.I_p * f[2])
    # step: nominal (with the fraction as a constant offset) until step_time_s, then the payload
    base = nom.replace(m_p=nom.m_p * (1 + u), l=nom.l * (1 + u), I_p=nom.I_p * (1 + u)) if u else nom
    if t < cfg.step_time_s:
        return base
    return _with_payload(base, cfg.payload_kg, cfg.payload_offset_m, cfg.payload_side_m)
