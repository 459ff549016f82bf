"""``hil layout --out FILE``: write the Foxglove layout for recordings and ``hil run --live``."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="FILE.json",
                   help="where to write the layout (Foxglove: Layouts > Import from file)")
    p.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")
    p.add_argument("--format", choices=("app", "sdk"), default="app",
                   help="app: the layout data Foxglove's Layouts > Import from file reads (configById, layout, "
                        "globalVariables, userNodes, playbackConfig; default); sdk: foxglove-sdk's layout "
                        "(version + content), which the import dialog does not read")


def run(args) -> int:
    from ..record.foxglove_layout import layout_json
    from ..record.output import write_output

    print(write_output(args.out, layout_json(args.format), overwrite=args.overwrite, what="layout"))
    return 0
