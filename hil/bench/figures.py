"""One benchmark figure (value, unit, target, how measured) and the comparison with a baseline."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from hil.bench.errors import BenchError

HIGHER, LOWER, INFO = "higher", "lower", "info"   # which direction is better
CHANGE_BAND = 0.10    # a ratio within 1 +- 10 % counts as unchanged (wall times vary +-40 % here)


@dataclass(frozen=True)
class Figure:
    """A measured figure; ``target`` is a floor (better=higher) or a ceiling (better=lower)."""

    key: str
    label: str
    value: float | int | None
    unit: str
    how: str
    target: float | None = None
    better: str = INFO
    section: str = ""

    @property
    def met(self) -> bool | None:
        """Whether the target is met; None without a target or a value; False for a NaN or inf value or target."""
        if self.target is None or self.value is None:
            return None
        if _non_finite(self.value) or _non_finite(self.target):
            return False                  # a NaN compares false both ways: it must not read as met or as absent
        if not _is_number(self.value):
            return None
        return self.value >= self.target if self.better == HIGHER else self.value <= self.target


def _non_finite(v) -> bool:
    """A float that is NaN or infinite (a figure that was computed but is no measurement)."""
    return isinstance(v, float) and not math.isfinite(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Comparison:
    """A figure beside its baseline: ratio = now / baseline, verdict in the figure's better direction."""

    key: str
    value: float
    baseline: float
    ratio: float | None
    verdict: str          # better | worse | same | changed (informational figures) | not finite (NaN/inf on a side)


def load_baseline(path: Path) -> dict:
    """The figures of a previous ``hil bench --json`` output."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise BenchError(f"baseline {path} not found", "pass a file written by 'hil bench --json > FILE'") from None
    except (OSError, ValueError) as exc:
        raise BenchError(f"baseline {path} is not readable JSON ({exc})",
                         "pass a file written by 'hil bench --json > FILE'") from None
    if not isinstance(data, dict) or not any(_is_number(v) for v in data.values()):
        raise BenchError(f"baseline {path} holds no benchmark figures",
                         "pass a file written by 'hil bench --json > FILE'")
    return data


def compare(figures: list[Figure], baseline: dict) -> list[Comparison]:
    """Each figure with a numeric value in both runs, beside the baseline's."""
    out = []
    for f in figures:
        base = baseline.get(f.key)
        if _non_finite(f.value) or _non_finite(base):       # json reads NaN and Infinity: name the side
            side = "now" if _non_finite(f.value) else "baseline"
            out.append(Comparison(f.key, f.value, base, None, f"not finite ({side})"))
            continue
        if not (_is_number(f.value) and _is_number(base)):
            continue
        ratio = f.value / base if base != 0 else None
        if ratio is None:
            verdict = "same" if f.value == 0 else "changed"
        elif abs(ratio - 1.0) <= CHANGE_BAND:
            verdict = "same"
        elif f.better == INFO:
            verdict = "changed"
        else:
            verdict = "better" if (ratio > 1.0) == (f.better == HIGHER) else "worse"
        out.append(Comparison(f.key, float(f.value), float(base), ratio, verdict))
    return out
