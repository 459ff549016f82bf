"""What defines a session: SessionConfig, its defaults and its validation (recorded as metadata)."""

from __future__ import annotations

import math

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError
from ..paths import FIRMWARE_ELF as DEFAULT_ELF
from ..paths import HOST_BINARY as DEFAULT_HOST
from ..paths import REPO_ROOT
from ..params import ParamTable
from .. import settings
from . import checks
from .verdict import VerdictCriteria
from plant.wire import CONTROLLER_NAMES, HilStatus

STATUS_LINK_LOSS = int(HilStatus.LINK_LOSS)   # from the dialect (plant.wire)
SCENARIOS = settings.SCENARIOS                 # the choice lists of hil.settings, the one place they live
CONTROLLERS = CONTROLLER_NAMES                 # h2, ah2 -> HIL_CONTROLLER values, from the dialect
VARIATIONS = settings.VARIATIONS
IO_MODES = ("serial", "pins")

__all__ = ["SessionConfig", "DEFAULT_ELF", "DEFAULT_HOST", "REPO_ROOT", "STATUS_LINK_LOSS", "SCENARIOS",
           "CONTROLLERS", "VARIATIONS"]


@dataclass
class SessionConfig:
    """Everything that defines a session; recorded as the file's metadata. The run settings' defaults and
    checks are hil.settings' (docs/settings.md), the same as the command line's."""

    target: str = "sim"                  # sim | host | a device path or pyserial URL
    scenario: str = settings.default("scenario")
    controller: str = settings.default("controller")
    uncertainty: float = settings.default("uncertainty")
    variation: str = settings.default("variation")
    rate_hz: float = settings.default("rate_hz")
    baud: int = settings.default("baud")             # params.toml [constants] BAUD
    duration_s: float | None = settings.default("duration_s")      # None: the whole trajectory
    seed: int = settings.default("seed")
    record: Path | None = None
    realtime: bool | None = None         # None: lockstep for sim/host, real time for boards
    elf: Path | None = None
    host_binary: Path | None = None
    params: dict[str, float] = field(default_factory=dict)
    timeout_s: float = 5.0               # longest wait for any reply (link time under simavr)
    handshake_timeout_s: float = 5.0
    float64_twin: bool = True            # run the float64 reference pipeline on the frames sent
    reset_on_open: bool = True           # boards: pulse DTR and wait for the bootloader
    boot_delay_s: float = 2.0
    faults: list[str] = field(default_factory=list)   # fault specs, see hil.faults (e.g. "corrupt=1e-3")
    signing_key: Path | None = None      # sign PARAM_SET / HIL_RESET (MAVLink 2) with this key file
    overwrite: bool = False              # replace an existing recording (only if the session runs to a verdict)
    verdict: VerdictCriteria = field(default_factory=VerdictCriteria)   # when the session passes
    profile: str = settings.default("profile")   # robot (Table 6's parts) or paper (the ideal robot)
    robot_toml: Path | None = settings.default("robot_toml")   # the robot profile's file (None: plant/robot.toml)
    io: str = "serial"                   # serial: sensors over the link; pins: on the robot board's pins (sim only)
    pin_faults: list[str] = field(default_factory=list)   # --io pins: parts failing at the pins (hil.session.pins)
    ideal: str = "none"                  # robot profile: non-idealities switched off (plant.robot_ideal), e.g. all

    def validate(self, table: ParamTable) -> None:
        """Reject unknown names, out-of-range numbers and unusable files with a message that says what to do."""
        checks.target(self.target)
        settings.check_run(**{s.field: getattr(self, s.field) for s in settings.SETTINGS if s.field != "params"})
        checks.finite_positive(self.timeout_s, "--timeout", "seconds")
        checks.finite_positive(self.handshake_timeout_s, "--timeout", "seconds")
        checks.profile(self.profile, self.robot_toml)
        self.ideal = checks.ideal(self.ideal, self.profile, self.io)
        for name, value in self.params.items():
            table.check(name, value)
        checks.one_rate_one_controller(self.params, self.rate_hz, CONTROLLERS[self.controller])
        if self.io == "pins" and self.elf is None:      # pins mode runs the robot board's build
            from ..paths import ROBOT_ELF

            self.elf = ROBOT_ELF
        if self.kind == "sim":
            checks.regular_file(self.elf or DEFAULT_ELF, "--firmware", "firmware ELF")
        if self.kind == "host":
            checks.host_executable(self.host_binary or DEFAULT_HOST)
        if self.signing_key is not None:
            checks.regular_file(self.signing_key, "--signing-key", "signing key",
                                "create one with 'python -m hil.signing keygen FILE'")
        if self.io not in IO_MODES:
            raise ConfigError(f"unknown --io '{self.io}'", "choose serial or pins")
        if self.io == "pins":
            if self.kind != "sim":
                raise ConfigError("--io pins needs --target sim (the bridge drives the firmware's pins)",
                                  "use --target sim, or --io serial to run a real board")
            if self.profile != "robot":
                raise ConfigError("--io pins needs --profile robot (motors driven by PWM duties)", "add --profile robot")
            from .pins import PinFault

            for spec in self.pin_faults:
                PinFault.parse(spec)
        elif self.pin_faults:
            raise ConfigError("--pin-fault needs --io pins", "add --io pins --target sim --profile robot")
        self.verdict.validate()

    @property
    def kind(self) -> str:
        return self.target if self.target in ("sim", "host") else "serial"

    @property
    def is_realtime(self) -> bool:
        return self.realtime if self.realtime is not None else self.kind == "serial"

    def controller_params(self) -> dict[str, float]:
        """The parameters a session sets on the board (the rest keep their defaults)."""
        values = {"CTRL_MODE": CONTROLLERS[self.controller], "CTRL_RATE": self.rate_hz}
        # the robot profile: the gearmotor's encoder counts and Lambda_hat's projection (an explicit --param wins)
        values.update(checks.profile_params(self.profile, self.robot_toml, self.scenario, self.ideal_switches))
        values.update(self.params)
        return values

    @property
    def ideal_switches(self) -> tuple:
        """The non-idealities switched off, as plant.robot_ideal names them."""
        from plant.robot_ideal import parse_ideal

        return parse_ideal(self.ideal)

    def world_config(self):
        """The plant's WorldConfig of this session (profile included)."""
        from plant.world import WorldConfig

        return WorldConfig(scenario=self.scenario, controller=self.controller, uncertainty=self.uncertainty,
                           variation=self.variation, seed=self.seed, control_rate_hz=self.rate_hz,
                           physics_rate_hz=physics_rate_for(self.rate_hz, WorldConfig.physics_rate_hz),
                           duration_s=self.duration_s, profile=self.profile, ideal=self.ideal_switches,
                           robot_toml=str(self.robot_toml) if self.robot_toml is not None else None)


def physics_rate_for(rate_hz: float, default_hz: float) -> float:
    """The plant's integration rate for a control rate: the default (200 Hz) where it is a whole multiple
    of the control rate, else the smallest whole multiple of the control rate above it (400 Hz: 400)."""
    n = max(1, math.ceil(default_hz / rate_hz - 1e-9))
    return n * rate_hz
