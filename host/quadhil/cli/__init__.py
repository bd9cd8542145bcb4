"""The `quadhil` command: build and flash the board, run the emulated closed loop, serve the
emulated board on a pty / TCP port, run real-time HIL, read and write a board's gains, config and
trajectory, plot and compare runs, sweep plant parameters, tune gains, report, watch live.

Exit codes: 0 success, 1 the run or check failed, 2 bad usage or input, 3 the target (port,
board, emulator) could not be reached or misbehaved; 130 stopped by SIGINT (Ctrl-C), 143 by
SIGTERM, 141 when stdout was closed (`quadhil ... | head`). Any other exception is a bug in
quadhil: it says so and keeps its traceback (exit 1)."""

# The commands (quadhil.cli.commands) are imported inside main(): they load numpy, scipy and the
# emulator, about a second, and a Ctrl-C in that second must end quietly like any other.

from __future__ import annotations

import os
import select
import signal
import sys
import threading
from contextlib import contextmanager

from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError

__all__ = ["EXIT_FAIL", "EXIT_TARGET", "EXIT_USAGE", "CliError", "Interrupted", "build_parser",
           "main"]

MAX_ARG_CHARS = 4096        # PATH_MAX: no option value is longer
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM: the command unwinds as at Ctrl-C (logs closed and marked, a real
    board disarmed) and exits 128 + the signal's number. The message is the signal's name,
    which a run log records as the reason it stopped."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_signalled: list[int] = []     # the stop signal that arrived, if one did


def _stop(signum, frame) -> None:
    # A second signal while the first one unwinds ends the process at once.
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_DFL)
    _signalled.append(signum)
    raise Interrupted(signum)


@contextmanager
def _signals_held():
    """Stop signals that arrive in the block are raised at its end (main thread only): raised
    inside a native module's initialisation one would surface as an ImportError, or abort the
    interpreter (nanobind's enums)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    old = {s: signal.signal(s, lambda signum, frame: held.append(signum)) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if held:
        _stop(held[0], None)


@contextmanager
def _native_imports_hold_signals():
    """Every native extension a command imports on first use (numpy, scipy, the dynamics core)
    initialises with the stop signals held."""
    from importlib.machinery import ExtensionFileLoader
    create, execute = ExtensionFileLoader.create_module, ExtensionFileLoader.exec_module

    def held_create(self, spec):
        with _signals_held():
            return create(self, spec)

    def held_exec(self, module):
        with _signals_held():
            return execute(self, module)
    ExtensionFileLoader.create_module, ExtensionFileLoader.exec_module = held_create, held_exec
    try:
        yield
    finally:
        ExtensionFileLoader.create_module, ExtensionFileLoader.exec_module = create, execute


def _import_commands():
    """quadhil.cli.commands, with a stop signal held until the imports are done."""
    with _signals_held():
        from quadhil.cli import commands
    return commands


@contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM raise Interrupted while the command runs (main thread only: signals
    are delivered there); the previous handlers come back afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _stop) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def check_arguments(argv: list[str]) -> None:
    """What no option takes: an empty value, one that is not valid UTF-8 (undecodable bytes
    arrive as lone surrogates) or one longer than a path can be."""
    for i, arg in enumerate(argv):
        if arg.startswith("--") and "=" in arg:            # --option=value
            option, _, value = arg.partition("=")
            name = f"argument {option[:40]}"
        else:
            value = arg
            name = f"argument {i + 1}" + (f" (after {argv[i - 1][:40]})" if i else "")
        if not value:
            raise CliError(f"{name}: empty value")
        try:
            arg.encode("utf-8")
        except UnicodeEncodeError:
            raise CliError(f"{name}: not valid UTF-8") from None
        if len(arg) > MAX_ARG_CHARS:
            raise CliError(f"{name}: {len(arg)} characters; at most {MAX_ARG_CHARS}")


def build_parser():
    from quadhil.cli import commands
    return commands.build_parser(__doc__)


def _stdout_closed() -> bool:
    """The reader of stdout went away (a pipe without readers reports an error when polled)."""
    try:
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLOUT)
        return any(ev & select.POLLERR for _, ev in poll.poll(0))
    except (OSError, ValueError):
        return False


def _say(message: str) -> None:
    try:
        print(message, file=sys.stderr)
    except OSError:             # stderr gone too: nothing left to tell
        pass


def main(argv: list[str] | None = None) -> int:
    try:
        with stop_on_signals():
            try:
                try:
                    check_arguments(sys.argv[1:] if argv is None else argv)
                except CliError as e:
                    _say(f"quadhil: error: {e}")
                    return e.code
                with _native_imports_hold_signals():
                    code = _import_commands().run(argv, __doc__)
                sys.stdout.flush()          # a closed stdout shows here, not at interpreter exit
                return code
            except (KeyboardInterrupt, ImportError) as e:
                if isinstance(e, ImportError) and not _signalled:
                    raise
                # a signal inside a later (lazy) import of a native module surfaces as its
                # ImportError: the signal is what stopped the command
                signum = e.signum if isinstance(e, Interrupted) else (
                    _signalled[0] if _signalled else signal.SIGINT)
                if "quadhil.loop.runlog" in sys.modules:    # else no log was ever opened
                    sys.modules["quadhil.loop.runlog"].close_open_logs(e)
                _say(f"quadhil: interrupted ({signal.Signals(signum).name})")
                return 128 + signum
            except BrokenPipeError:
                if not _stdout_closed():
                    raise
                # Like a Unix tool killed by SIGPIPE, quietly; stdout now leads nowhere so that
                # Python's final flush does not fail again.
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                return 128 + signal.SIGPIPE
    except Interrupted as e:    # as the handlers went in or out, outside the command's own try
        _say(f"quadhil: interrupted ({signal.Signals(e.signum).name})")
        return 128 + e.signum
