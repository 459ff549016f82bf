"""Replay a recording's rig->firmware bytes into a back-end and record what comes back.

The ``/link/tx`` raw records are the input, byte-exact and in recorded order.
Under simavr each record is injected at its recorded link_ns (emulated ns since
power-on), so a deterministic firmware sees exactly the same byte timing; the
host build gets them in order, waiting for the reply to each request; the
float64 reference decodes them and runs ``plant.reference.Pipeline``.

Modules, each importing only those before it: pins (a pins-mode recording's pin traffic and the
board's own readings), core (records, config, result, output; the host and reference targets),
sim (the simavr target), run (``replay``: one entry that picks the target).

May import: hil.record, hil.link and hil's base modules, and plant; never hil.faults, hil.session,
hil.check, hil.campaign, hil.bench or hil.cli.
"""

from .core import (REPLAY_METADATA_NAME, RX_TOPIC, STATUS_LINK_LOSS, TARGETS, TX_TOPIC, FirmwareCrashed,
                   ReplayConfig, ReplayError, ReplayResult, TxRecord, cut_records, frame_dict, iter_reference,
                   last_rx_ns, read_tx_records, reference_outputs, reference_params)
from .pins import BOARD_RANGES_NEW, PinReplay, board_frame, read_board_sensors
from .run import replay

__all__ = ["replay", "ReplayConfig", "ReplayResult", "ReplayError", "FirmwareCrashed", "TxRecord", "TARGETS",
           "TX_TOPIC", "RX_TOPIC", "REPLAY_METADATA_NAME", "STATUS_LINK_LOSS", "read_tx_records", "cut_records",
           "last_rx_ns", "frame_dict", "reference_params", "iter_reference", "reference_outputs",
           "BOARD_RANGES_NEW", "board_frame", "read_board_sensors", "PinReplay"]
