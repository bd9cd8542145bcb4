"""The `quadhil` command: build and flash the board, run the emulated closed loop, serve the
emulated board on a pty / TCP port, run real-time HIL, read and write a board's gains, config and
trajectory, plot and compare runs, sweep plant parameters, tune gains, report, watch live.

Exit codes: 0 success, 1 the run or check failed, 2 bad usage or input, 3 the target (port,
board, emulator) could not be reached or misbehaved."""

# Each command group is a module whose register(subparsers) adds its commands with their handler
# as `func`; this module only builds the parser, dispatches and maps exceptions to exit codes.
# The command modules import at their top, except scipy and matplotlib (quadhil.analysis), the
# view server (aiohttp) and Dask, which load where they are used so that a command that does not
# need them starts without them.

from __future__ import annotations

import argparse
import sys

from quadhil.board.msp import MspError
from quadhil.cli import analysis, baseline, board, emu, experiments, firmware, hil, run, view
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError
from quadhil.emulator import EmulatorError
from quadhil.experiments import ExperimentError
from quadhil.loop.hil_frame import StateOutOfRange
from quadhil.loop.lockstep import RunError
from quadhil.pio import PioError

GROUPS = (firmware, run, emu, hil, board, analysis, experiments, baseline, view)
# The first match wins: StateOutOfRange is a ValueError, but a state the run flew out of range.
EXIT_CODES = (
    (MspError, EXIT_TARGET),
    ((PioError, RunError, StateOutOfRange, EmulatorError), EXIT_FAIL),
    ((ExperimentError, ValueError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
      PermissionError), EXIT_USAGE),
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="quadhil", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        group.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("quadhil: interrupted", file=sys.stderr)
        return 130
    except CliError as e:
        print(f"quadhil: error: {e}", file=sys.stderr)
        return e.code
    except Exception as e:
        for kinds, code in EXIT_CODES:
            if isinstance(e, kinds):
                print(f"quadhil: error: {e}", file=sys.stderr)
                return code
        raise
