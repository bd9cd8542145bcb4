"""The parser of every command and the dispatch: each command group is a module whose
register(subparsers) adds its commands with their handler as `func`; exceptions are mapped to
the exit codes here (the package's main() adds signals and a closed stdout)."""

# The command modules import only what their parsers need (the protocol, the axes, option
# types); numpy, scipy, matplotlib, the emulator, the loop, the view server (aiohttp) and Dask
# load in the command that uses them, so that --help and the light commands start at once
# (tests/cli/test_cli_startup.py holds that; bench/bench_cli.py times it).

from __future__ import annotations

import argparse
import sys

from quadhil.cli import (analysis, baseline, board, emu, experiments, firmware, freq, hil,
                         identify, profile, run, view)
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError
from quadhil.errors import InputError

GROUPS = (firmware, run, profile, emu, hil, board, analysis, experiments, freq, baseline, identify,
          view)
# The first match wins: StateOutOfRange is a ValueError, but a state the run flew out of range.
# The project's errors are named by module: one whose module the command never loaded cannot
# have been raised, and naming it here must not load it.
EXIT_CODES = (
    ((("quadhil.board.msp", "MspError"),), EXIT_TARGET),
    ((("quadhil.pio", "PioError"), ("quadhil.loop.core", "RunError"),
      ("quadhil.loop.hil_frame", "StateOutOfRange"), ("quadhil.emulator.binding", "EmulatorError"),
      ("quadhil.files", "WriteFailed")),
     EXIT_FAIL),
    ((("quadhil.experiments.errors", "ExperimentError"), InputError, FileNotFoundError,
      IsADirectoryError, NotADirectoryError, PermissionError), EXIT_USAGE),
)


def _loaded(kinds) -> tuple[type, ...]:
    """The classes of `kinds` (a class, or a (module, name) pair) whose module is loaded."""
    out = []
    for k in kinds:
        if isinstance(k, tuple):
            module = sys.modules.get(k[0])
            if module is not None:
                out.append(getattr(module, k[1]))
        else:
            out.append(k)
    return tuple(out)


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
            if isinstance(e, _loaded(kinds)):
                print(f"quadhil: error: {e}", file=sys.stderr)
                return code
        if isinstance(e, OSError) and e.filename is not None:   # a path the command was given
            print(f"quadhil: error: {e}", file=sys.stderr)
            return EXIT_USAGE
        if isinstance(e, BrokenPipeError):      # stdout closed: main() ends quietly
            raise
        print(f"quadhil: internal error: {type(e).__name__}: {e}\nThis is a bug in quadhil, not in "
              "what you gave it: please report it with the traceback that follows.",
              file=sys.stderr)
        raise
