"""Parameters: the true robot (Table 1 + friction, torque limit), the controller's
parameters and shared constants read from firmware/params.toml (the one place they live)."""
from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .errors import ParamError

PARAMS_TOML = Path(__file__).resolve().parent.parent / "firmware" / "params.toml"


@dataclass(frozen=True)
class RobotParams:
    """The true robot: Table 1 nominal values, geometry angle phi, Coulomb friction, torque limit.

    fric is the Coulomb friction magnitude per wheel in units of tau (wheel torque / r, N);
    fric_eps is the wheel rate (rad/s) of the tanh smoothing of sgn(psi') used for integration.
    """

    r: float = 0.05
    l: float = 0.02
    d: float = 0.25
    m_p: float = 3.1
    m_w: float = 0.35
    I_p: float = 0.032
    I_w: float = 6.25e-4
    phi: float = 0.0
    fric: float = 0.5
    fric_eps: float = 0.1
    tau_max: float = 1.5

    def __post_init__(self) -> None:
        for name in ("r", "d", "m_p", "fric_eps"):
            if not getattr(self, name) > 0.0:
                raise ParamError(f"RobotParams.{name}={getattr(self, name)!r} must be > 0; pass a positive value")
        for name in ("m_w", "I_p", "I_w", "fric", "tau_max"):
            if not getattr(self, name) >= 0.0:
                raise ParamError(f"RobotParams.{name}={getattr(self, name)!r} must be >= 0; pass a non-negative value")
        if not abs(self.phi) < math.pi / 4:
            raise ParamError(f"RobotParams.phi={self.phi!r} must lie in (-pi/4, pi/4) so the lever arm is positive")

    @property
    def lever(self) -> float:
        """Lever arm L = 2 d sin(pi/4 - phi) (= sqrt(2) d at phi = 0)."""
        return 2.0 * self.d * math.sin(math.pi / 4 - self.phi)

    @property
    def M0(self) -> float:
        """Known wheel part of the translational mass, 4 (m_w + I_w / r^2)."""
        return 4.0 * (self.m_w + self.I_w / self.r ** 2)

    @property
    def J0(self) -> float:
        """Known wheel part of the rotational inertia, 8 (m_w + I_w/r^2) d^2 sin^2(pi/4 - phi)."""
        return 8.0 * (self.m_w + self.I_w / self.r ** 2) * self.d ** 2 * math.sin(math.pi / 4 - self.phi) ** 2

    @property
    def lam(self) -> tuple[float, float, float]:
        """True Lambda = [m_p, m_p l, I_p + 2 m_p l^2] (the parameters the AH2 law estimates)."""
        return (self.m_p, self.m_p * self.l, self.I_p + 2.0 * self.m_p * self.l ** 2)

    def replace(self, **changes: Any) -> "RobotParams":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class ParamSpec:
    """One [[param]] entry of params.toml: default, range and doc."""

    name: str
    default: float
    min: float
    max: float
    doc: str = ""
    unit: str = ""
    index: int = 0


def _load_toml(path: Path | None) -> dict:
    p = Path(path) if path is not None else PARAMS_TOML
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ParamError(f"params file {p} not found; pass path= to the firmware/params.toml") from None


def param_specs(path: Path | None = None) -> dict[str, ParamSpec]:
    """All [[param]] entries of params.toml by name, in param_index order."""
    data = _load_toml(path)
    specs: dict[str, ParamSpec] = {}
    for i, entry in enumerate(data.get("param", [])):
        specs[entry["name"]] = ParamSpec(
            name=entry["name"], default=float(entry["default"]), min=float(entry["min"]),
            max=float(entry["max"]), doc=entry.get("doc", ""), unit=entry.get("unit", ""), index=i)
    return specs


@dataclass(frozen=True)
class HilConstants:
    """The [constants] table of params.toml: sensor encodings and ranger mounts."""

    ACC_LSB_PER_G: float = 4096.0
    GYRO_LSB_PER_DPS: float = 262.144
    HEADING_LSB_PER_TURN: int = 65536       # binary angle: the int16 heading wraps with the angle
    RANGE_NO_ECHO: int = 65535
    RANGE_MIN_MM: int = 20
    RANGE_MAX_MM: int = 4000
    GRAVITY: float = 9.80665
    RANGER_X: tuple = (0.40, -0.40, 0.20, -0.20, 0.20, -0.20)
    RANGER_Y: tuple = (0.0, 0.0, 0.194, 0.194, -0.194, -0.194)
    RANGER_BEARING: tuple = (0.0, math.pi, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2)
    RANGER_CONE_DEG: float = 15.0

    @property
    def HEADING_RAD_PER_LSB(self) -> float:  # noqa: N802 - named like the constants it derives from
        """2 pi / HEADING_LSB_PER_TURN."""
        return 2.0 * math.pi / self.HEADING_LSB_PER_TURN

    @classmethod
    def from_toml(cls, path: Path | None = None) -> "HilConstants":
        """Read [constants]; names this class does not use (F_CPU_HZ, FW_VERSION...) are ignored."""
        table = _load_toml(path).get("constants", {})
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name in table:
                v = table[f.name]
                kwargs[f.name] = tuple(float(x) for x in v) if isinstance(v, list) else v
        return cls(**kwargs)


_INT_PARAMS = ("CTRL_MODE", "TELEM_DIV", "LINK_LOSS_N")


@dataclass(frozen=True)
class ControllerParams:
    """The controller's parameters (firmware/params.toml [[param]]), float64, names as on the board.

    Parameters in the toml that the reference does not use are kept in `extra`.
    """

    CTRL_MODE: int = 1
    CTRL_RATE: float = 100.0
    BETA: float = 0.5
    PD_RATIO: float = 1.0
    GAMMA_1: float = 0.001
    GAMMA_2: float = 0.01
    GAMMA_3: float = 0.01
    LAM0_1: float = 3.1
    LAM0_2: float = 0.062
    LAM0_3: float = 0.03448
    R_WHEEL: float = 0.05
    D_CENTER: float = 0.25
    PHI: float = 0.0
    M_WHEEL: float = 0.35
    I_WHEEL: float = 6.25e-4
    FRIC: float = 0.5
    FRIC_DEADBAND: float = 0.05
    TAU_MAX: float = 1.5
    ENC_CPR: float = 1320.0
    GUARD_DIST: float = 0.35
    GUARD_GAIN: float = 20.0
    RANGE_TIMEOUT: float = 0.3
    TELEM_DIV: int = 10
    LINK_LOSS_N: int = 3
    extra: Mapping[str, float] = field(default_factory=dict)
    constants: HilConstants = field(default_factory=HilConstants)

    @classmethod
    def from_toml(cls, path: Path | None = None, **overrides: float) -> "ControllerParams":
        """Defaults from params.toml, then overrides; raises ParamError on an unknown name or out-of-range value."""
        specs = param_specs(path)
        unknown = [k for k in overrides if k not in specs]
        if unknown:
            raise ParamError(f"unknown controller parameter {unknown[0]!r}; valid names: {', '.join(specs)}")
        own = {f.name for f in dataclasses.fields(cls)} - {"extra", "constants"}
        missing = sorted(own - set(specs))
        if missing:
            raise ParamError(f"params.toml lacks parameter {missing[0]!r}; restore it in firmware/params.toml")
        values: dict[str, float] = {}
        for name, spec in specs.items():
            v = overrides.get(name, spec.default)
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ParamError(f"parameter {name}={v!r} is not a number; pass a float") from None
            if not (spec.min <= v <= spec.max) or math.isnan(v):
                raise ParamError(f"parameter {name}={v!r} out of range [{spec.min:g}, {spec.max:g}]; pick a value inside it")
            values[name] = v
        kwargs: dict[str, Any] = {n: (int(round(values[n])) if n in _INT_PARAMS else values[n]) for n in own}
        kwargs["extra"] = {n: v for n, v in values.items() if n not in own}
        kwargs["constants"] = HilConstants.from_toml(path)
        return cls(**kwargs)

    def replace(self, **changes: float) -> "ControllerParams":
        """A copy with some parameters changed, range-checked against params.toml."""
        specs = param_specs()
        for name, v in changes.items():
            if name not in specs:
                raise ParamError(f"unknown controller parameter {name!r}; valid names: {', '.join(specs)}")
            spec = specs[name]
            if not (spec.min <= float(v) <= spec.max):
                raise ParamError(f"parameter {name}={v!r} out of range [{spec.min:g}, {spec.max:g}]; pick a value inside it")
        own = {n: (int(round(v)) if n in _INT_PARAMS else float(v)) for n, v in changes.items()
               if n not in self.extra}
        extra = dict(self.extra)
        extra.update({n: float(v) for n, v in changes.items() if n in self.extra})
        return dataclasses.replace(self, extra=extra, **own)

    def as_dict(self) -> dict[str, float]:
        """All parameters by board name (for PARAM_SET), extra ones included."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("extra", "constants")}
        out.update(self.extra)
        return out

    @functools.cached_property
    def lever(self) -> float:
        """Lever arm L = 2 d sin(pi/4 - phi) of the controller's model."""
        return 2.0 * self.D_CENTER * math.sin(math.pi / 4 - self.PHI)

    @functools.cached_property
    def M0(self) -> float:
        """Known translational wheel mass 4 (m_w + I_w / r^2) of the controller's model."""
        return 4.0 * (self.M_WHEEL + self.I_WHEEL / self.R_WHEEL ** 2)

    @functools.cached_property
    def J0(self) -> float:
        """Known rotational wheel inertia 8 (m_w + I_w/r^2) d^2 sin^2(pi/4 - phi)."""
        return 8.0 * (self.M_WHEEL + self.I_WHEEL / self.R_WHEEL ** 2) * self.D_CENTER ** 2 * math.sin(math.pi / 4 - self.PHI) ** 2

    @functools.cached_property
    def lam0(self) -> tuple[float, float, float]:
        """Nominal Lambda (LAM0_1..3)."""
        return (self.LAM0_1, self.LAM0_2, self.LAM0_3)

    @property
    def dt(self) -> float:
        """Control period 1 / CTRL_RATE (s)."""
        return 1.0 / self.CTRL_RATE
