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


MAX_NAME_LEN = 16   # a MAVLink param_id holds 16 characters


@dataclass(frozen=True)
class ParamSpec:
    """One [[param]] entry of params.toml: default, range, doc and whether it must be an integer."""

    name: str
    default: float
    min: float
    max: float
    doc: str = ""
    unit: str = ""
    index: int = 0
    integer: bool = False


@dataclass(frozen=True)
class ParamTable:
    """params.toml as read once: the settable parameters in param_index order and [constants].

    The one parser of the file: the plant, the rig and the firmware's header generator all call load().
    """

    specs: Mapping[str, ParamSpec]
    constants: Mapping[str, Any]
    profiles: Mapping[str, Mapping[str, float]] = field(default_factory=dict)   # [profiles.NAME] tables

    @classmethod
    def load(cls, path: Path | None = None) -> "ParamTable":
        """Read and check params.toml (names, duplicates, required keys, defaults inside their range)."""
        p = Path(path) if path is not None else PARAMS_TOML
        try:
            with open(p, "rb") as fh:
                data = tomllib.load(fh)
        except FileNotFoundError:
            raise ParamError(f"params file {p} not found; pass path= to the firmware/params.toml") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParamError(f"{p} is not valid TOML ({exc}); fix the file") from None
        specs: dict[str, ParamSpec] = {}
        for i, raw in enumerate(data.get("param", [])):
            for key in ("name", "default", "min", "max"):
                if key not in raw:
                    raise ParamError(f"{p}: [[param]] #{i} lacks '{key}'; add it")
            name = raw["name"]
            if not (isinstance(name, str) and 0 < len(name) <= MAX_NAME_LEN and name.isascii()):
                raise ParamError(f"{p}: param name {name!r} must be 1..{MAX_NAME_LEN} ASCII characters")
            if name in specs:
                raise ParamError(f"{p}: param {name!r} appears twice; keep one")
            lo, hi, dflt = float(raw["min"]), float(raw["max"]), float(raw["default"])
            if not lo <= dflt <= hi:
                raise ParamError(f"{p}: {name} default {dflt} outside [{lo}, {hi}]; fix the range")
            integer = all(isinstance(raw[k], int) and not isinstance(raw[k], bool) for k in ("default", "min", "max"))
            specs[name] = ParamSpec(name=name, default=dflt, min=lo, max=hi, doc=str(raw.get("doc", "")),
                                    unit=str(raw.get("unit", "")), index=i, integer=integer)
        if not specs:
            raise ParamError(f"{p}: no [[param]] entries; restore them")
        profiles: dict[str, dict[str, float]] = {}
        for prof, values in data.get("profiles", {}).items():
            for name, v in values.items():
                if name not in specs:
                    raise ParamError(f"{p}: [profiles.{prof}] sets unknown parameter {name!r}; use a [[param]] name")
                if not (isinstance(v, (int, float)) and specs[name].min <= v <= specs[name].max):
                    raise ParamError(f"{p}: [profiles.{prof}] {name} = {v!r} outside [{specs[name].min:g}, "
                                     f"{specs[name].max:g}]; fix the value")
            profiles[prof] = {n: float(v) for n, v in values.items()}
        return cls(specs, dict(data.get("constants", {})), profiles)

    def profile_values(self, name: str) -> dict[str, float]:
        """The parameters a plant profile sets on the board ([profiles.NAME]; none for a profile without a table)."""
        return dict(self.profiles.get(name, {}))

    def __getitem__(self, name: str) -> ParamSpec:
        try:
            return self.specs[name]
        except KeyError:
            raise ParamError(f"unknown controller parameter {name!r}", f"known ones: {', '.join(self.specs)}") from None

    def check(self, name: str, value: float) -> float:
        """``value`` as a float if ``name`` exists and it lies in range (NaN never does)."""
        spec = self[name]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParamError(f"parameter {name}={value!r} is not a number; pass a float") from None
        if not spec.min <= v <= spec.max:
            raise ParamError(f"parameter {name}={value!r} out of range [{spec.min:g}, {spec.max:g}]",
                             f"give a value in [{spec.min:g}, {spec.max:g}] {spec.unit}".rstrip())
        return v

    def defaults(self) -> dict[str, float]:
        return {n: s.default for n, s in self.specs.items()}

    def default(self, name: str) -> float:
        """One parameter's default (what dataclass fields elsewhere take instead of a copied literal)."""
        return self[name].default

    def constant(self, name: str) -> Any:
        """One [constants] entry; a missing one is an error in params.toml, not a silent default."""
        try:
            return self.constants[name]
        except KeyError:
            raise ParamError(f"params.toml [constants] lacks {name!r}; restore it in firmware/params.toml") from None


@functools.lru_cache(maxsize=8)
def _table_at(path: Path, mtime_ns: int) -> ParamTable:
    return ParamTable.load(path)


def param_table(path: Path | None = None) -> ParamTable:
    """The table at ``path`` (default firmware/params.toml), parsed once per version of the file."""
    p = Path(path) if path is not None else PARAMS_TOML
    try:
        mtime = p.stat().st_mtime_ns
    except OSError:
        return ParamTable.load(p)        # raises the clear not-found error
    return _table_at(p.resolve(), mtime)


def param_specs(path: Path | None = None) -> dict[str, ParamSpec]:
    """All [[param]] entries of params.toml by name, in param_index order."""
    return dict(param_table(path).specs)


@dataclass(frozen=True)
class HilConstants:
    """The [constants] table of params.toml: sensor encodings and ranger mounts (no defaults here:
    every value comes from the table, so construct with from_toml())."""

    ACC_LSB_PER_G: float
    GYRO_LSB_PER_DPS: float
    HEADING_LSB_PER_TURN: int       # binary angle: the int16 heading wraps with the angle
    RANGE_NO_ECHO: int
    PWM_MAX: int                    # HIL_ACTUATOR.duty full scale (8-bit PWM)
    ADAPT_FOLD_EVERY: int           # Lambda_hat's fold (and projection) schedule
    RANGE_MIN_MM: int
    RANGE_MAX_MM: int
    GRAVITY: float
    RANGER_X: tuple
    RANGER_Y: tuple
    RANGER_BEARING: tuple
    RANGER_CONE_DEG: float

    @property
    def HEADING_RAD_PER_LSB(self) -> float:  # noqa: N802 - named like the constants it derives from
        """2 pi / HEADING_LSB_PER_TURN."""
        return 2.0 * math.pi / self.HEADING_LSB_PER_TURN

    @classmethod
    def from_toml(cls, path: Path | None = None) -> "HilConstants":
        """Read [constants]; names this class does not use (F_CPU_HZ, FW_VERSION...) are ignored."""
        table = param_table(path)
        kwargs = {}
        for f in dataclasses.fields(cls):
            v = table.constant(f.name)
            kwargs[f.name] = tuple(float(x) for x in v) if isinstance(v, list) else v
        return cls(**kwargs)


@dataclass(frozen=True)
class ControllerParams:
    """The controller's parameters (firmware/params.toml [[param]]), float64, names as on the board.

    No defaults are written here: from_toml() takes every value from the table. Parameters in the
    toml that the reference does not use are kept in `extra`; integer-valued ones are ints.
    """

    CTRL_MODE: int
    CTRL_RATE: float
    BETA: float
    PD_RATIO: float
    GAMMA_1: float
    GAMMA_2: float
    GAMMA_3: float
    LAM0_1: float
    LAM0_2: float
    LAM0_3: float
    R_WHEEL: float
    D_CENTER: float
    PHI: float
    M_WHEEL: float
    I_WHEEL: float
    FRIC: float
    FRIC_DEADBAND: float
    TAU_MAX: float
    ENC_CPR: float
    GUARD_DIST: float
    GUARD_GAIN: float
    RANGE_TIMEOUT: float
    TELEM_DIV: int
    LINK_LOSS_N: int
    MOTOR_KT: float
    MOTOR_KE: float
    MOTOR_R: float
    GEAR_EFF: float
    DRV_VDROP: float
    DRV_RDROP: float
    DRV_ILIM: float
    LAM_PROJECT: int
    LAM_MAX_1: float
    LAM_MAX_2: float
    LAM_MAX_3: float
    extra: Mapping[str, float]
    constants: HilConstants

    @classmethod
    def from_toml(cls, path: Path | None = None, **overrides: float) -> "ControllerParams":
        """Defaults from params.toml, then overrides; raises ParamError on an unknown name or out-of-range value."""
        table = param_table(path)
        for name in overrides:
            table[name]                     # unknown names are refused before anything else
        own = {f.name for f in dataclasses.fields(cls)} - {"extra", "constants"}
        missing = sorted(own - set(table.specs))
        if missing:
            raise ParamError(f"params.toml lacks parameter {missing[0]!r}; restore it in firmware/params.toml")
        values = {name: table.check(name, overrides.get(name, spec.default)) for name, spec in table.specs.items()}
        kwargs: dict[str, Any] = {n: _typed(table[n], values[n]) for n in own}
        kwargs["extra"] = {n: v for n, v in values.items() if n not in own}
        kwargs["constants"] = HilConstants.from_toml(path)
        return cls(**kwargs)

    def replace(self, **changes: float) -> "ControllerParams":
        """A copy with some parameters changed, range-checked against params.toml."""
        table = param_table()
        checked = {name: table.check(name, v) for name, v in changes.items()}
        own = {n: _typed(table[n], v) for n, v in checked.items() if n not in self.extra}
        extra = dict(self.extra)
        extra.update({n: v for n, v in checked.items() if n in self.extra})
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


def _typed(spec: ParamSpec, value: float) -> float | int:
    """An integer parameter (integer default and range in the table) as an int, others as floats."""
    return int(round(value)) if spec.integer else float(value)
