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
import re
import shutil
import subprocess
import sys
import zlib
from functools import lru_cache
from pathlib import Path
from types import ModuleType

from .paths import GENERATED_PYTHON

DIALECT_NAME = "mecanum_hil"
XML_PATH = Path(__file__).resolve().parent / "dialect" / f"{DIALECT_NAME}.xml"


class DialectError(RuntimeError):
    """The dialect could not be generated or does not match the firmware's."""


def sources(xml_path: Path = XML_PATH) -> list[Path]:
    """The dialect XML and, in include order, the files it includes.

    An include is taken from beside the XML if a copy is there, else from the
    definitions that ship with pymavlink (minimal.xml).
    """
    import pymavlink.dialects.v20 as v20

    shipped = Path(v20.__file__).resolve().parent
    out = [xml_path]
    for name in re.findall(r"<include>\s*([^<\s]+)\s*</include>", xml_path.read_text()):
        local = xml_path.parent / name
        path = local if local.exists() else shipped / name
        if not path.exists():
            raise DialectError(f"{xml_path.name} includes {name}, which is neither beside it nor in pymavlink",
                               "install pymavlink (make setup) or put a copy of it next to the XML")
        out.extend(p for p in sources(path) if p not in out)
    return out


def dialect_hash(xml_path: Path = XML_PATH) -> int:
    """CRC-32 over the bytes of the dialect XML and its includes: the firmware reports the same value."""
    crc = 0
    for path in sources(xml_path):
        crc = zlib.crc32(path.read_bytes(), crc)
    return crc & 0xFFFFFFFF


def stage(dest: Path, xml_path: Path = XML_PATH) -> Path:
    """Copy the XML and its includes into ``dest`` (where mavgen resolves includes); returns the staged XML."""
    dest.mkdir(parents=True, exist_ok=True)
    for path in sources(xml_path):
        target = dest / path.name
        if not target.exists() or target.read_bytes() != path.read_bytes():
            shutil.copyfile(path, target)
    return dest / xml_path.name


def generated_dir() -> Path:
    """Folder of the generated Python module (build output, never committed)."""
    override = os.environ.get("HIL_GEN_DIR")
    return Path(override) if override else GENERATED_PYTHON


def generate(out_dir: Path | None = None, xml_path: Path = XML_PATH) -> Path:
    """Run mavgen (Python3, wire protocol 2.0) if the module is missing or stale."""
    out_dir = out_dir or generated_dir()
    target = out_dir / f"{DIALECT_NAME}.py"
    if target.exists() and all(target.stat().st_mtime >= p.stat().st_mtime for p in sources(xml_path)):
        return target
    out_dir.mkdir(parents=True, exist_ok=True)
    staged = stage(out_dir.parent / "xml", xml_path)
    tmp = out_dir / f".{DIALECT_NAME}.{os.getpid()}.py"
    proc = subprocess.run(
        [sys.executable, "-m", "pymavlink.tools.mavgen", "--lang=Python3",
         "--wire-protocol=2.0", f"--output={tmp}", str(staged)],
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


def installed_path() -> Path:
    """Where pymavlink's own tools (mavutil's dialect=, mavlogdump, MAVProxy) look the dialect up by name."""
    import pymavlink.dialects.v20 as v20

    return Path(v20.__path__[0]) / f"{DIALECT_NAME}.py"


def install() -> tuple[Path, bool]:
    """Put the generated module where pymavlink looks dialects up (this interpreter's pymavlink), so
    ``--dialect mecanum_hil`` works in MAVProxy, mavlogdump and MAVExplorer; (path, whether it changed).
    Idempotent; rerun after the XML changes (``make build`` does) or pymavlink is reinstalled."""
    module = generate()
    target = installed_path()
    data = module.read_bytes()
    if target.exists() and target.read_bytes() == data:
        return target, False
    tmp = target.with_name(f".{target.name}.{os.getpid()}")
    try:
        tmp.write_bytes(data)
        tmp.replace(target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise DialectError(f"cannot write {target} ({exc.strerror}): pymavlink's folder is not writable; "
                           "install into a virtual environment you own (make build does it for .venv)") from None
    return target, True


def install_state() -> str:
    """'current', 'stale' (an older dialect) or 'missing', for the pymavlink of this interpreter."""
    target = installed_path()
    if not target.exists():
        return "missing"
    return "current" if target.read_bytes() == generate().read_bytes() else "stale"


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
    parser.add_argument("--stage", type=Path, metavar="DIR", help="copy the XML and its includes to DIR, print the path")
    parser.add_argument("--hash", action="store_true", help="print the dialect hash only (0x........)")
    parser.add_argument("--install", action="store_true",
                        help="also put the module where pymavlink's tools look dialects up (hil dialect --install)")
    args = parser.parse_args(argv)
    if args.install:
        target, changed = install()
        print(f"{DIALECT_NAME} {'installed' if changed else 'already current'}: {target}")
        return 0
    if args.stage:
        print(stage(args.stage))
        return 0
    if args.hash:
        print(f"0x{dialect_hash():08x}")
        return 0
    path = generate() if args.generate else generated_dir() / f"{DIALECT_NAME}.py"
    print(f"{DIALECT_NAME} hash=0x{dialect_hash():08x} module={path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
