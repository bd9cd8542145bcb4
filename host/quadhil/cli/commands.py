"""The parser of every command and the dispatch: each command group is a module whose
register(subparsers) adds its commands with their handler as `func`; exceptions are mapped to
the exit codes here (the package's main() adds signals and a closed stdout)."""

# The command modules import at their top, except scipy and matplotlib (quadhil.analysis), the
# view server (aiohttp) and Dask, which load where they are used so that a command that does not
# need them starts without them.

from __future__ import annotations

import argparse
import sys

from quadhil.board.msp import MspError
from quadhil.cli import (analysis, baseline, board, emu, experiments, firmware, freq, hil,
                         identify, profile, run, view)
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError
from quadhil.emulator import EmulatorError
from quadhil.experiments import ExperimentError
from quadhil.loop.hil_frame import StateOutOfRange
from quadhil.loop.lockstep import RunError
from quadhil.pio import PioError

GROUPS = (firmware, run, profile, emu, hil, board, analysis, experiments, freq, baseline, identify,
          view)
# The first match wins: StateOutOfRange is a ValueError, but a state the run flew out of range.
EXIT_CODES = (
    (MspError, EXIT_TARGET),
    ((PioError, RunError, StateOutOfRange, EmulatorError), EXIT_FAIL),
    ((ExperimentError, ValueError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
      PermissionError), EXIT_USAGE),
)


def build_parser(description: str | None = None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="quadhil", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        group.register(sub)
    return p


def run(argv: list[str] | None, description: str | None = None) -> int:
    """Parse (each option's type checks its value) and run the command; a failure is one line
    on stderr and its exit code."""
    try:
        args = build_parser(description).parse_args(argv)
        return args.func(args)
    except CliError as e:
        print(f"quadhil: error: {e}", file=sys.stderr)
        return e.code
    except Exception as e:
        for kinds, code in EXIT_CODES:
            if isinstance(e, kinds):
                print(f"quadhil: error: {e}", file=sys.stderr)
                return code
        if isinstance(e, OSError) and e.filename is not None:   # a path the command was given
            print(f"quadhil: error: {e}", file=sys.stderr)
            return EXIT_USAGE
        raise
