"""Before control starts: the handshake (who is there, does it speak our dialect) and the parameters."""

from __future__ import annotations

from .. import dialect
from ..errors import ConfigError, HandshakeError, LinkTimeout
from ..protocol import PARAM_REJECTED_INDEX, FirmwareIdentity
from ..timeout import Timeout


def handshake(port, table, recorder=None) -> FirmwareIdentity:
    """HEARTBEAT from the rig until the firmware answers with HIL_FIRMWARE_INFO; refuse a foreign build.

    Repeated, because bytes sent while the MCU boots (or before the host build's
    pty has a reader) are lost, as on a real board.
    """
    cfg = port.cfg
    wall_limit = Timeout(cfg.handshake_timeout_s * (1 if cfg.kind != "sim" else 20))
    link_limit = Timeout(cfg.handshake_timeout_s, clock=port.now_ns)
    info = None
    while info is None:
        port.send(port.encoder.heartbeat())
        try:
            _, info = port.wait_for(lambda m: m.get_type() == "HIL_FIRMWARE_INFO", 0.25, "HIL_FIRMWARE_INFO")
        except LinkTimeout:
            if link_limit.expired() or wall_limit.expired():
                raise LinkTimeout(
                    f"the firmware on {cfg.target} did not answer the handshake "
                    f"(HEARTBEAT -> HIL_FIRMWARE_INFO) within {cfg.handshake_timeout_s:g} s",
                    port.silence_hint()) from None
    ident = port.identity = FirmwareIdentity.from_msg(info, port.boot_count or 0)
    want = dialect.dialect_hash()
    if ident.dialect_hash != want:
        raise HandshakeError(
            f"the firmware speaks dialect 0x{ident.dialect_hash:08x}, this rig 0x{want:08x}",
            "rebuild the firmware from this checkout ('make') and, for a board, flash it (hil flash --port P)")
    fw_want = int(table.constants["FW_VERSION"])
    if ident.fw_version != fw_want:
        raise HandshakeError(
            f"firmware version {ident.version_str} does not match the rig's "
            f"{fw_want // 10000}.{fw_want // 100 % 100}.{fw_want % 100}",
            "flash the firmware built from this checkout")
    if getattr(cfg, "io", "serial") == "pins" and ident.board != "robot":
        # a board that reads its sensors from the frames would run a pins session without reading a pin
        raise HandshakeError(
            f"--io pins needs the robot board's firmware (its drivers read the pins); board {ident.board!r} answered",
            "use --firmware build/robot/mecanum_hil_robot.elf (make build), or --io serial for this firmware")
    if getattr(cfg, "io", "serial") == "serial" and ident.board == "robot":
        # the robot board steps on what its pins read, not on the frames' sensor values: the loop would
        # close around parts nobody drives
        raise HandshakeError(
            "the robot board's firmware reads its sensors on its pins, which --io serial does not drive",
            "run it with --io pins --target sim --profile robot, or use the serial board's firmware "
            "(build/avr/mecanum_hil.elf)")
    if recorder is not None:
        recorder.metadata("hil.firmware", {
            "board": ident.board, "fw_version": ident.version_str, "build_id": f"0x{ident.build_id:08x}",
            "dialect_hash": f"0x{ident.dialect_hash:08x}", "cycle_hz": str(ident.cycle_hz),
            "sram_static": str(ident.sram_static), "param_count": str(ident.param_count),
            "boot_count": str(port.boot_count if port.boot_count is not None else "")})
    port.log(2, f"handshake: board={ident.board} fw={ident.version_str} "
                f"dialect=0x{want:08x} build=0x{ident.build_id:08x}")
    return ident


def set_param(port, table, name: str, value: float) -> None:
    """PARAM_SET until acknowledged by PARAM_VALUE; ConfigError when the firmware keeps another value."""
    port.send(port.encoder.param_set(name, value))

    def is_ack(m):
        if m.get_type() != "PARAM_VALUE":
            return False
        pid = m.param_id.decode() if isinstance(m.param_id, bytes) else m.param_id
        return pid.rstrip("\x00") == name

    try:
        _, ack = port.wait_for(is_ack, port.cfg.timeout_s, f"PARAM_VALUE acknowledging {name}")
    except LinkTimeout as exc:
        if port.cfg.signing_key is not None:
            raise
        raise LinkTimeout(exc.problem, "a board built to require signed changes ignores unsigned ones: "
                                       "pass --signing-key FILE with its key") from None
    if ack.param_index == PARAM_REJECTED_INDEX or abs(ack.param_value - float(value)) > 1e-6 * max(1.0, abs(value)):
        raise ConfigError(f"the firmware rejected {name}={value} (it keeps {ack.param_value:g})",
                          f"give a value in [{table[name].min:g}, {table[name].max:g}]")
    port.log(2, f"param {name}={value:g}")


def prepare(port, table, pose, recorder=None) -> None:
    """Handshake, every parameter of the session, then HIL_RESET to the start pose (acknowledged)."""
    cfg = port.cfg
    handshake(port, table, recorder)
    for name, value in cfg.controller_params().items():
        set_param(port, table, name, value)
    if recorder is not None:     # every parameter in force on the board
        in_force = {**table.defaults(), **cfg.controller_params()}
        recorder.metadata("hil.params", {k: repr(float(v)) for k, v in in_force.items()})
    port.send(port.encoder.reset(pose))
    port.wait_for(lambda m: m.get_type() == "HIL_TELEMETRY", cfg.timeout_s, "HIL_TELEMETRY acknowledging HIL_RESET")
