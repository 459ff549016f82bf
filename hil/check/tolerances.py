"""The tolerances ``hil check`` holds a recording to (hil/tolerances.toml), loaded and validated."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .loading import CheckError

TOLERANCES_PATH = Path(__file__).resolve().parent.parent / "tolerances.toml"
SIGNALS = ("torque", "lambda_hat", "est_pos", "est_vel")
GROWTH_SIGNALS = ("lambda_hat", "est_pos", "est_vel")


@dataclass(frozen=True)
class Tolerances:
    """The parsed tolerances.toml: its version and its tables."""

    version: int
    path: str
    data: dict

    @classmethod
    def load(cls, path: Path | None = None) -> "Tolerances":
        """Read and validate a tolerances file (default hil/tolerances.toml)."""
        path = Path(path or TOLERANCES_PATH)
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise CheckError(f"cannot read tolerances {path}: {exc}", "fix the TOML or pass another --tolerances")
        if not isinstance(data.get("version"), int):
            raise CheckError(f"tolerances {path} has no integer 'version' key", "add version = N at the top")
        for key in ("numerics", "timing", "resources", "tracking"):
            if key not in data:
                raise CheckError(f"tolerances {path} lacks the [{key}] table", "restore it from hil/tolerances.toml")
        for sig in SIGNALS:
            if sig not in data["numerics"]:
                raise CheckError(f"tolerances {path} lacks [numerics.{sig}]", "restore it from hil/tolerances.toml")
        return cls(int(data["version"]), str(path), data)

    def with_timing_pct(self, pct: float | None) -> "Tolerances":
        """These tolerances with another allowed slowdown against the baseline (--max-slowdown)."""
        if pct is None:
            return self
        data = {**self.data, "timing": {**self.data["timing"], "vs_baseline_pct": float(pct)}}
        return Tolerances(self.version, self.path, data)

    def signal(self, name: str) -> dict:
        return self.data["numerics"][name]

    def budget(self, rate_hz: float, io: str = "serial") -> tuple[float, float]:
        """(step, loop) cycle budget at rate_hz: a listed rate, else the nearest one scaled with the period.
        ``io`` "pins": the robot board's budget with its drivers' interrupt load ([timing.budget_pins])."""
        name = "budget_pins" if io == "pins" else "budget"
        table = self.data["timing"].get(name, {})
        if not table:
            raise CheckError(f"tolerances have no [timing.{name}.\"RATE\"] table", "add one (e.g. \"100\")")
        rates = {float(k): v for k, v in table.items()}
        if rate_hz in rates:
            b = rates[rate_hz]
            return float(b["step_cycles"]), float(b["loop_cycles"])
        near = min(rates, key=lambda r: abs(r - rate_hz))
        scale = near / rate_hz
        return float(rates[near]["step_cycles"]) * scale, float(rates[near]["loop_cycles"]) * scale
