"""``hil dialect``: where the generated MAVLink dialect lives, and how mavutil and MAVProxy use it."""

from __future__ import annotations

import argparse

RECIPE = """\
pymavlink's tools find the dialect by name once it is installed into their pymavlink
('hil dialect --install'; make build does it for the project's .venv; state here: {state}):
    MAVLINK20=1 mavlogdump.py --dialect={name} recording.tlog        # after 'hil export REC --tlog recording.tlog'
    MAVLINK20=1 mavproxy.py --master=udpin:127.0.0.1:14550 --dialect={name} --cmd="watch HIL_ACTUATOR"
    MAVLINK20=1 python -c "from pymavlink import mavutil; m = mavutil.mavlink_connection('udpin:127.0.0.1:14550', dialect='{name}')"
Without installing (this Python only):
    import os; os.environ["MAVLINK20"] = "1"            # before pymavlink is imported
    import pymavlink.dialects.v20 as v20
    v20.__path__.append("{folder}")
The live mirror ('hil run --mavlink-forward udp:127.0.0.1:14550') is one way: what mavutil or MAVProxy send
back never reaches the firmware.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--install", action="store_true",
                   help="put the generated module into this Python's pymavlink (dialects/v20), where MAVProxy, "
                        "mavlogdump and MAVExplorer look '--dialect mecanum_hil' up; rerun after the XML changes")
    p.add_argument("--path", action="store_true",
                   help="print only the generated Python module's path (for scripts); without it, the path "
                        "and the mavutil / MAVProxy recipe")


def run(args) -> int:
    from ..dialect import DIALECT_NAME, DialectError, generate, install, install_state
    from ..errors import HilError

    try:
        module = generate()
        if args.install:
            target, changed = install()
            print(f"dialect {DIALECT_NAME} {'installed' if changed else 'already current'}: {target}")
            return 0
        state = install_state()
    except DialectError as exc:
        raise HilError(str(exc)) from None
    if args.path:
        print(module)
        return 0
    print(f"dialect {DIALECT_NAME}: {module} (MAVLink 2, generated from hil/dialect/{DIALECT_NAME}.xml)")
    print(RECIPE.format(folder=module.parent, name=DIALECT_NAME, state=state))
    return 0
