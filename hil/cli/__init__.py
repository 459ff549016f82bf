"""The ``hil`` command line: one subcommand per job, each in its own module.

Every subcommand module offers ``add_arguments(parser)`` and ``run(args) -> int``.
Exit codes CI can rely on: 0 pass, 1 failure or regression found, 2 could not
run (bad argument, missing build, silent port, unreadable file), 130 interrupted.

May import: anything in hil and plant (the top layer); nothing imports it but hil.__main__ and tools.
"""

from __future__ import annotations

import argparse
import importlib
import os
import stat
import sys
from pathlib import Path

from .. import __version__
from ..errors import UserError

# name -> (module, one-line help). Order is the order of `hil --help`.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("hil.cli.run", "run a HIL session against simavr, the host build or a board"),
    "sim": ("hil.cli.sim", "closed loop with the float64 reference, no link"),
    "replay": ("hil.cli.replay", "re-feed a recording's rig-to-firmware bytes, byte-exact at their recorded times, into a back-end"),
    "check": ("hil.cli.check", "check a recording / firmware build against tolerances and a baseline"),
    "info": ("hil.cli.info", "channels, counts, duration and metadata of a recording"),
    "plot": ("hil.cli.plot", "the paper's figure set and link/timing plots from a recording"),
    "recover": ("hil.cli.info", "rewrite a truncated recording as a complete, indexed file"),
    "ports": ("hil.cli.board", "list serial ports, marking Arduino Megas"),
    "flash": ("hil.cli.board", "program a board with avrdude"),
    "board": ("hil.cli.board", "start a virtual Arduino Mega 2560 (hil board virtual)"),
    "farm": ("hil.cli.farm", "a labgrid board farm of virtual Megas (hil farm up --virtual N)"),
    "bench": ("hil.cli.bench", "measure speed, cost and headroom"),
    "golden": ("hil.cli.golden", "regenerate the golden recordings"),
    "campaign": ("hil.cli.campaign", "run grids of runs in parallel (local or Dask) and report their statistics"),
    "export": ("hil.cli.export", "a recording's MAVLink traffic as a MAVProxy .tlog, and each direction's raw bytes"),
    "layout": ("hil.cli.layout", "write the Foxglove layout for recordings and the live view"),
    "dialect": ("hil.cli.dialect", "where the generated MAVLink dialect lives, and how mavutil/MAVProxy use it"),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line on stderr (what is wrong, where the help is) and exit 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="hil", description="mecanum-hil: hardware-in-the-loop rig for the AH2/H2 mecanum controller.")
    parser.add_argument("--version", action="version", version=f"mecanum-hil {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:  # a subsystem not built yet must not break the others
            sp.set_defaults(_unavailable=f"'hil {name}' is unavailable: {exc}")
            continue
        adder = getattr(module, f"add_{name}_arguments", None) or module.add_arguments
        runner = getattr(module, f"run_{name}", None) or module.run
        adder(sp)
        sp.set_defaults(_run=runner)
    return parser


# Options naming a file the command reads or writes: a FIFO or device there would block the
# command (or feed it forever), so those are refused before anything runs.
FILE_OPTIONS = ("file", "src", "dst", "firmware", "host_binary", "signing_key", "baseline", "tolerances",
                "record", "out", "junit", "keep_replay", "tlog", "raw_tx", "raw_rx")
BROKEN_PIPE_EXIT = 128 + 13   # what a shell reports for a program ended by SIGPIPE


def special_file_error(args: argparse.Namespace) -> str | None:
    """The one-line refusal for the first file option that names a FIFO, device or socket, or None."""
    for name in FILE_OPTIONS:
        value = getattr(args, name, None)
        if not isinstance(value, Path):
            continue
        try:
            mode = os.stat(value).st_mode
        except OSError:
            continue  # missing or unreadable: the command says so in its own words
        if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISSOCK(mode):
            shown = name if name in ("file", "src", "dst") else "--" + name.replace("_", "-")
            return (f"{shown} {value} is not a regular file (a FIFO, device or socket); "
                    "pass a regular file (copy the data to disk first)")
    return None


def _one_line(exc: BaseException) -> str:
    """str(exc) plus its notes (e.g. where a failed session's recording was kept), on one line."""
    return "; ".join([str(exc), *getattr(exc, "__notes__", ())])


def _quiet_stdout() -> None:
    """The reader of stdout went away (``hil info F | head -1``): send the rest to /dev/null."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    if getattr(args, "_unavailable", None):
        print(f"hil: error: {args._unavailable}", file=sys.stderr)
        return 2
    refused = special_file_error(args)
    if refused:
        print(f"hil: error: {refused}", file=sys.stderr)
        return 2
    try:
        code = int(args._run(args) or 0)
        sys.stdout.flush()   # a closed pipe shows here, where it is handled, not at exit
        return code
    except BrokenPipeError:
        _quiet_stdout()
        return BROKEN_PIPE_EXIT
    except KeyboardInterrupt as exc:
        where = "; ".join(getattr(exc, "__notes__", ())) or "everything recorded so far is kept"
        print(f"hil: interrupted; {where}", file=sys.stderr)
        return 130
    except UserError as exc:
        if args.debug:
            raise
        print(f"hil: error: {_one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except Exception as exc:  # every failure gets one line, the traceback only on --debug
        if args.debug:
            raise
        print(f"hil: error: {type(exc).__name__}: {_one_line(exc)} (run with --debug for the traceback)",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
