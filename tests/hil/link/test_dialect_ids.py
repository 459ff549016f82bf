"""The dialect's message ids against every dialect XML the installed pymavlink ships.

Our own messages must use ids that no shipped dialect uses (ids 180-185 collided with
ardupilotmega's, so a mavutil client of that dialect read our frames as BAD_DATA); the
standard messages we copy (PARAM_*) must keep their standard id, name and CRC extra.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pymavlink

from hil import dialect

SHIPPED_ROOT = Path(pymavlink.__file__).resolve().parent


def shipped_xmls() -> list[Path]:
    """Every message-definition XML in the installed pymavlink (dialects/v10, v20, and any other)."""
    return sorted(p for p in SHIPPED_ROOT.rglob("*.xml") if ET.parse(p).getroot().tag == "mavlink")


def message_ids(xml: Path) -> dict[int, str]:
    """id -> name of the messages defined in one XML (its includes are separate files)."""
    return {int(m.get("id")): m.get("name") for m in ET.parse(xml).getroot().iter("message")}


def test_no_shipped_dialect_uses_our_message_ids():
    xmls = shipped_xmls()
    assert len(xmls) >= 10 and any(p.name == "ardupilotmega.xml" for p in xmls), \
        f"pymavlink's dialect XMLs not found under {SHIPPED_ROOT}"
    ours = message_ids(dialect.XML_PATH)
    clashes = []
    for xml in xmls:
        for msg_id, name in message_ids(xml).items():
            if msg_id in ours and ours[msg_id] != name:
                clashes.append(f"{ours[msg_id]} (id {msg_id}) is {name} in {xml.relative_to(SHIPPED_ROOT)}")
    assert not clashes, "message id collisions:\n" + "\n".join(clashes)


def test_copied_standard_messages_match_common():
    """PARAM_REQUEST_LIST / PARAM_VALUE / PARAM_SET: same id and CRC extra as common.xml's, so any
    MAVLink client decodes them; only our own HIL_* messages are new."""
    from pymavlink.dialects.v20 import common

    mod = dialect.load()
    own = {name for name in message_ids(dialect.XML_PATH).values() if name.startswith("HIL_")}
    assert len(own) == 7                 # HIL_BOARD_SENSORS (30186): the robot board's own readings
    for msg_id, name in message_ids(dialect.XML_PATH).items():
        if name in own:
            assert msg_id not in common.mavlink_map
            continue
        ours, std = mod.mavlink_map[msg_id], common.mavlink_map[msg_id]
        assert (ours.msgname, ours.crc_extra) == (std.msgname, std.crc_extra), name
