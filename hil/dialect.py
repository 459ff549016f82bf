"""The MAVLink dialect of the link: generation, loading and identity.

``hil/dialect/mecanum_hil.xml`` is the one source of truth. mavgen turns it
into a Python module (here) and C headers (the firmware build), both with wire
protocol 2.0. The generated module is build output: it lives under
``build/gen/python`` and is regenerated whenever the XML is newer.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import zlib
from functools import lru_cache
from pathlib import Path
from types import ModuleType

DIALECT_NAME = "mecanum_hil"
XML_PATH = Path(__file__).resolve().parent / "dialect" / f"{DIALECT_NAME}.xml"
REPO_ROOT = Path(__file__).resolve().parent.parent


class DialectError(RuntimeError):
    """The dialect could not be generated or does not match the firmware's."""


def dialect_hash(xml_path: Path = XML_PATH) -> int:
    """CRC-32 of the dialect XML's bytes: the firmware reports the same value."""
    return zlib.crc32(xml_path.read_bytes()) & 0xFFFFFFFF


def generated_dir() -> Path:
    """Folder of the generated Python module (build output, never committed)."""
    override = os.environ.get("HIL_GEN_DIR")
    return Path(override) if override else REPO_ROOT / "build" / "gen" / "python"


def generate(out_dir: Path | None = None, xml_path: Path = XML_PATH) -> Path:
    """Run mavgen (Python3, wire protocol 2.0) if the module is missing or stale."""
    out_dir = out_dir or generated_dir()
    target = out_dir / f"{DIALECT_NAME}.py"
    if target.exists() and target.stat().st_mtime >= xml_path.stat().st_mtime:
        return target
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / f".{DIALECT_NAME}.{os.getpid()}.py"
    proc = subprocess.run(
        [sys.executable, "-m", "pymavlink.tools.mavgen", "--lang=Python3",
         "--wire-protocol=2.0", f"--output={tmp}", str(xml_path)],
        capture_output=True, text=True)
    if proc.returncode != 0 or not tmp.exists():
        raise DialectError(f"mavgen failed on {xml_path.name}: "
                           f"{(proc.stderr or proc.stdout).strip().splitlines()[-1:]}; "
                           "check the XML (it must validate) and that pymavlink is installed")
    tmp.replace(target)
    return target


@lru_cache(maxsize=None)
def load() -> ModuleType:
    """Import the generated dialect module (generating it first if needed)."""
    path = generate()
    spec = importlib.util.spec_from_file_location(DIALECT_NAME, path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def enable_mavutil() -> str:
    """Make ``pymavlink.mavutil`` find this dialect by name; returns the name.

    mavutil looks dialects up in ``pymavlink.dialects.v20.__path__`` and needs
    MAVLINK20 set before it is first imported.
    """
    os.environ.setdefault("MAVLINK20", "1")
    generate()
    import pymavlink.dialects.v20 as v20

    folder = str(generated_dir())
    if folder not in v20.__path__:
        v20.__path__.append(folder)
    return DIALECT_NAME


def codec(src_system: int = 255, src_component: int = 190):
    """A fresh MAVLink encoder/decoder object of the dialect (one per link side)."""
    mod = load()
    mav = mod.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
    mav.robust_parsing = True
    return mav


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.dialect",
                                     description="Generate the Python dialect module and print its identity.")
    parser.add_argument("--generate", action="store_true", help="(re)generate the module if stale")
    args = parser.parse_args(argv)
    path = generate() if args.generate else generated_dir() / f"{DIALECT_NAME}.py"
    print(f"{DIALECT_NAME} hash=0x{dialect_hash():08x} module={path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
