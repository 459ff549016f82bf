"""A campaign spec: the grid of runs (axes x seeds), from a TOML file or the command line, and its gates.

Every axis is a list; the campaign is their product in a fixed order, so the same spec always expands to
the same runs with the same ids (a run's id is a hash of its whole configuration: resume and determinism
checks key on it). TOML layout (see hil/campaign/specs/*.toml):

    [campaign]
    name = "quick"
    target = ["reference"]              # reference | sim | host
    scenario = ["rect"]
    controller = ["h2", "ah2"]
    profile = ["paper", "robot"]        # plant profiles (plant/profiles.py); default paper
    uncertainty = [0.0, 0.2]
    variation = ["const"]
    seeds = "0..9"                      # a range, a list, or a mix: [0, 3, "10..19"]
    duration_s = 20.0                   # or a list (an axis); absent: the whole trajectory
    [campaign.params]                   # controller parameter axes (the firmware parameter table's names)
    BETA = [0.4, 0.5]
    [[gate]]                            # exit 1 when one fails
    metric = "rms_position_error_m"
    ratio = "ah2/h2"
    stat = "upper"
    below = 0.5
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Optional

from .. import settings
from ..errors import ConfigError
from ..session import REPO_ROOT
from ..farm.pool import is_pool, pool_targets     # a labgrid farm's places as one target (hil.campaign.farm)
from plant.profiles import PROFILES, ROBOT_TOML     # paper (the paper's ideal robot) and robot (Table 6's parts)

TARGETS = ("reference", "sim", "host")
AXES = ("target", "scenario", "controller", "profile", "uncertainty", "variation", "duration_s", "firmware")
GATE_STATS = ("mean", "lower", "upper", "max", "min")
MAX_RUNS = 200_000       # runs of one campaign: a grid beyond it is a typo (and would not fit in memory as rows)


def parse_seeds(value: Any) -> list[int]:
    """'0..99' (inclusive), 7, [0, 3, '10..19'] -> sorted unique seeds; ConfigError on anything else."""
    items = value if isinstance(value, list) else [value]
    out: set[int] = set()
    for item in items:
        if isinstance(item, bool):
            raise ConfigError(f"seeds: {item!r} is not a seed", "write e.g. seeds = \"0..99\" or [0, 1, 2]")
        if isinstance(item, int):
            out.add(item)
            continue
        text = str(item).strip()
        lo, sep, hi = text.partition("..")
        try:
            a, b = (int(lo), int(hi)) if sep else (int(text), int(text))
            if b < a:
                raise ValueError
        except ValueError:
            raise ConfigError(f"seeds: {text!r} is not a seed or a range", "write e.g. \"0..99\" (inclusive)") from None
        if b - a + 1 > MAX_RUNS:
            raise ConfigError(f"seeds: {text!r} is {b - a + 1:,} seeds, more than a campaign may run "
                              f"({MAX_RUNS:,} runs)", "give a smaller range, e.g. \"0..99\"")
        out.update(range(a, b + 1))
    if not out or min(out) < 0:
        raise ConfigError("seeds: need at least one seed >= 0", "write e.g. seeds = \"0..9\"")
    return sorted(out)


@dataclass(frozen=True)
class Gate:
    """One pass/fail criterion on the results: a metric's cell statistic, or a paired ratio's, below a bound."""

    metric: str
    below: float
    stat: str = "upper"                  # of the 95 % interval, or the mean / max / min over a cell
    ratio: Optional[str] = None          # "ah2/h2": the paired ratio of the two controllers, by seed
    where: dict = field(default_factory=dict)   # only cells whose axes have these values

    def describe(self) -> str:
        """One line naming the criterion."""
        what = f"{self.ratio.upper()} {self.metric} ratio" if self.ratio else self.metric
        stat = {"upper": "upper 95 % bound", "lower": "lower 95 % bound"}.get(self.stat, self.stat)
        where = "".join(f", {k}={v}" for k, v in sorted(self.where.items()))
        return f"{what} {stat} below {self.below:g}{where}"


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its whole configuration (what the worker needs besides the firmware bytes)."""

    index: int
    target: str
    scenario: str
    controller: str
    profile: str
    uncertainty: float
    variation: str
    seed: int
    duration_s: Optional[float]
    rate_hz: float
    params: tuple                        # ((name, value), ...) sorted by name
    firmware: str = ""                   # ELF (sim) or host binary (host); "" for reference
    firmware_sha256: str = ""
    profile_sha256: str = ""             # robot: sha256 of the plant/robot.toml the run uses (checked on the worker)
    fail: bool = False                   # a run that fails on purpose (tests, and to check the failure path)

    def config(self) -> dict:
        """The configuration as a plain dict (what the run id hashes, minus the index)."""
        d = asdict(self)
        d.pop("index")
        d["params"] = dict(self.params)
        return d

    @property
    def run_id(self) -> str:
        """A stable id of the configuration: same spec entry, same id, on any machine (a build counts by its
        sha256, not by the path it was found at)."""
        cfg = self.config()
        cfg.pop("firmware")
        blob = json.dumps(cfg, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass
class CampaignSpec:
    """The grid: each axis a list of values; params maps a parameter name to its list of values."""

    name: str = "campaign"
    target: list = field(default_factory=lambda: ["reference"])
    # an axis the spec does not give is hil.settings' default (both controllers: a campaign compares them)
    scenario: list = field(default_factory=lambda: [settings.default("scenario")])
    controller: list = field(default_factory=lambda: list(settings.COMPARED))
    profile: list = field(default_factory=lambda: [settings.default("profile")])
    uncertainty: list = field(default_factory=lambda: [settings.default("uncertainty")])
    variation: list = field(default_factory=lambda: [settings.default("variation")])
    duration_s: list = field(default_factory=lambda: [settings.default("duration_s")])
    firmware: list = field(default_factory=list)     # ELFs / host binaries: an axis for sim and host runs
    seeds: list = field(default_factory=lambda: [settings.default("seed")])
    rate_hz: float = settings.default("rate_hz")
    params: dict = field(default_factory=dict)
    gates: list = field(default_factory=list)
    fail_seeds: list = field(default_factory=list)   # seeds whose runs fail on purpose
    source: str = ""                                 # the TOML text (kept in the results file)

    def validate(self) -> None:
        """Every axis value known and in range; ConfigError (exit 2) naming the first bad one."""
        from ..params import ParamTable

        if not self.target or any(t not in TARGETS and not is_pool(t) for t in self.target):   # labgrid:* / labgrid:PLACE
            raise ConfigError(f"campaign axis target: {self.target!r} is not a list of {', '.join(TARGETS)}",
                              f"use {', '.join(TARGETS)}")
        for axis in settings.GRID_AXES:          # hil.settings' choices and ranges, as on the command line
            values = getattr(self, axis)
            if not values:
                raise ConfigError(f"campaign axis {axis} is empty", f"give at least one value, e.g. "
                                                                   f"{axis} = [{settings.default(axis)!r}]")
            for v in values:
                try:
                    settings.check(axis, v)
                except ConfigError as exc:
                    raise ConfigError(f"campaign axis {axis}: {exc.problem}", exc.fix) from None
        for seed in self.seeds:
            settings.check("seed", seed)
        settings.check("rate_hz", self.rate_hz)
        rate = self.rate_hz
        table = ParamTable.load()
        lo, hi = table["CTRL_RATE"].min, table["CTRL_RATE"].max
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and lo <= rate <= hi):
            raise ConfigError(f"campaign rate_hz {rate!r} is out of range", f"give {lo:g} to {hi:g} Hz, e.g. --rate 100")
        n = self.size()
        if n > MAX_RUNS:
            raise ConfigError(f"the campaign grid has {n:,} runs, more than a campaign may run ({MAX_RUNS:,})",
                              "split it into several campaigns, or give fewer seeds or axis values")
        for d in self.duration_s:
            if d is not None and not (isinstance(d, (int, float)) and math.isfinite(d) and d > 0):
                raise ConfigError(f"campaign axis duration_s: {d!r} must be positive seconds", "e.g. 20.0")
        for name, values in self.params.items():
            if not values:
                raise ConfigError(f"campaign param {name} has no values", f"write e.g. {name} = [0.5]")
            for v in values:
                table.check(name, float(v))
        if self.firmware:
            from .firmware import check_builds_used

            check_builds_used(list(self.target), list(self.firmware))
        for g in self.gates:
            if g.stat not in GATE_STATS:
                raise ConfigError(f"gate on {g.metric}: stat {g.stat!r} unknown", f"use {', '.join(GATE_STATS)}")
            if not (isinstance(g.below, (int, float)) and g.below == g.below and abs(g.below) != float("inf")):
                raise ConfigError(f"gate on {g.metric}: below = {g.below!r} is not a finite number (nothing is "
                                  "below NaN, everything below inf)", "write a finite limit, e.g. below = 0.5")
            if g.ratio is not None and len(g.ratio.split("/")) != 2:
                raise ConfigError(f"gate ratio {g.ratio!r} is not A/B", "write e.g. ratio = \"ah2/h2\"")

    def size(self) -> int:
        """How many runs the grid expands to (before any file is read): builds count as at least one."""
        n = len(self.seeds) * max(1, len(self.firmware))
        for axis in ("target", "scenario", "controller", "profile", "uncertainty", "variation", "duration_s"):
            n *= len(getattr(self, axis))
        for values in self.params.values():
            n *= len(values)
        return n

    def expand(self) -> list[RunSpec]:
        """All runs, in a fixed order (axes as listed in AXES, then params by name, then seeds)."""
        from .firmware import firmware_for, sha256_file

        profile_sha = {p: sha256_file(ROBOT_TOML) if p == "robot" else "" for p in self.profile}
        names = sorted(self.params)
        param_grid = list(itertools.product(*(self.params[n] for n in names))) or [()]
        runs: list[RunSpec] = []
        for target, scenario, controller, profile, unc, var, dur in itertools.product(
                pool_targets(self.target), self.scenario, self.controller, self.profile, self.uncertainty, self.variation,
                self.duration_s):
            builds = [("", "")] if target == "reference" or is_pool(target) else firmware_for(target, self.firmware)
            for (fw, sha), pvals in itertools.product(builds, param_grid):
                for seed in self.seeds:
                    runs.append(RunSpec(len(runs), target, scenario, controller, profile, float(unc), var, int(seed),
                                        None if dur is None else float(dur), float(self.rate_hz),
                                        tuple((n, float(v)) for n, v in zip(names, pvals)), fw, sha,
                                        profile_sha[profile], seed in self.fail_seeds))
        return runs


def _as_list(value: Any) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def load_spec(path: Path) -> CampaignSpec:
    """Read a spec TOML; ConfigError (exit 2) with the file and the problem on anything wrong."""
    from ..record.output import require_regular

    require_regular(path, "campaign spec")
    try:
        text = Path(path).read_text()
        data = tomllib.loads(text)
    except OSError as exc:
        raise ConfigError(f"cannot read campaign spec {path}: {exc.strerror}", "give an existing TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"campaign spec {path} is not valid TOML: {exc}", "fix the file") from None
    spec = spec_from_dict(data, source=text, origin=str(path))
    return spec


def spec_from_dict(data: dict, source: str = "", origin: str = "spec") -> CampaignSpec:
    """A CampaignSpec from the parsed TOML tables (unknown keys are errors: a typo must not pass silently)."""
    camp = dict(data.get("campaign", {}))
    unknown = set(data) - {"campaign", "gate"}
    if unknown:
        raise ConfigError(f"{origin}: unknown table {sorted(unknown)[0]!r}", "use [campaign] and [[gate]]")
    spec = CampaignSpec(source=source)
    for key, value in camp.items():
        if key in ("target", "scenario", "controller", "profile", "uncertainty", "variation", "firmware", "duration_s"):
            setattr(spec, key, _as_list(value))
        elif key in ("seeds", "fail_seeds"):
            setattr(spec, key, parse_seeds(value) if value != [] else [])
        elif key == "rate_hz":
            spec.rate_hz = float(value)
        elif key == "name":
            spec.name = str(value)
        elif key == "params":
            spec.params = {str(k): [float(x) for x in _as_list(v)] for k, v in dict(value).items()}
        else:
            raise ConfigError(f"{origin}: unknown campaign key {key!r}",
                              "use name, target, scenario, controller, profile, uncertainty, variation, seeds, "
                              "duration_s, rate_hz, firmware, params, fail_seeds")
    gates = []
    for g in data.get("gate", []):
        try:
            gates.append(Gate(metric=str(g["metric"]), below=float(g["below"]), stat=str(g.get("stat", "upper")),
                              ratio=g.get("ratio"), where=dict(g.get("where", {}))))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{origin}: a [[gate]] needs metric and below ({exc})",
                              "write e.g. metric = \"rms_position_error_m\", below = 0.5") from None
    spec.gates = gates
    spec.validate()
    return spec


def to_toml(spec: CampaignSpec) -> str:
    """The spec as TOML text (kept with the results when it came from the command line)."""
    lines = ["[campaign]", f"name = {json.dumps(spec.name)}"]
    for axis in ("target", "scenario", "controller", "profile", "uncertainty", "variation", "firmware"):
        lines.append(f"{axis} = {json.dumps(getattr(spec, axis))}")
    durs = [d for d in spec.duration_s if d is not None]
    if durs:
        lines.append(f"duration_s = {json.dumps(durs)}")
    lines.append(f"seeds = {json.dumps(spec.seeds)}")
    if spec.fail_seeds:
        lines.append(f"fail_seeds = {json.dumps(spec.fail_seeds)}")
    lines.append(f"rate_hz = {spec.rate_hz!r}")
    if spec.params:
        lines.append("[campaign.params]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in sorted(spec.params.items())]
    for g in spec.gates:
        lines.append("[[gate]]")
        lines += [f"metric = {json.dumps(g.metric)}", f"below = {g.below!r}", f"stat = {json.dumps(g.stat)}"]
        if g.ratio:
            lines.append(f"ratio = {json.dumps(g.ratio)}")
        if g.where:
            lines.append("where = {" + ", ".join(f"{k} = {json.dumps(v)}" for k, v in g.where.items()) + "}")
    return "\n".join(lines) + "\n"


def default_spec_path(name: str) -> Path:
    """A shipped spec by name (quick -> hil/campaign/specs/quick.toml)."""
    return Path(__file__).resolve().parent / "specs" / f"{name}.toml"


__all__ = ["CampaignSpec", "Gate", "RunSpec", "load_spec", "spec_from_dict", "parse_seeds", "to_toml",
           "default_spec_path", "TARGETS", "PROFILES", "REPO_ROOT"]
