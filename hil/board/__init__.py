"""The virtual Arduino Mega: launcher and registry (virtual.py), its RFC 2217 front, its flash image.

May import: hil's base modules (errors, paths) and hil.record.output (the output rule); nothing above them.
"""

from hil.board.image import write_image
from hil.board.virtual import VirtualBoard, VirtualBoardConfig, registry_dir, running_boards

__all__ = ["VirtualBoard", "VirtualBoardConfig", "registry_dir", "running_boards", "write_image"]
