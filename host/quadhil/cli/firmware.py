"""`quadhil build` and `quadhil flash`: the firmware with PlatformIO, and written to a board
through its bootloader with avrdude."""

from __future__ import annotations

from pathlib import Path

from quadhil.board.client import open_target
from quadhil.board.flashing import FlashError, flash
from quadhil.board.msp import MspError
from quadhil.cli import options as opt
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, CliError
from quadhil.cli.output import warn
from quadhil.cli.values import Number, Target
from quadhil.pio import run_pio

ENV = "megaatmega2560"


def register(sub) -> None:
    b = sub.add_parser("build", help=f"build the firmware (PlatformIO env {ENV})")
    b.set_defaults(func=cmd_build)

    f = sub.add_parser("flash", help="write the firmware to a board through its bootloader "
                                     "(avrdude), then check the board runs it")
    f.add_argument("--port", "--target", dest="target", required=True, type=Target("--port"),
                   help="the board's serial device, e.g. /dev/ttyACM0 or the pty of `quadhil "
                        "emu --bootloader` (not socket:// or emu: the bootloader needs the "
                        "device)")
    opt.add_elf_option(f)
    f.add_argument("--timeout", type=Number("--timeout", 0, 3600, lo_open=True, unit="s"),
                   default=120.0, help="give up the upload after this many s (default 120)")
    f.set_defaults(func=cmd_flash)


def cmd_build(args) -> int:
    run_pio(["run", "-e", ENV])
    return 0


def cmd_flash(args) -> int:
    from quadhil.board import build_hash      # pyelftools
    if args.target == "emu" or "://" in args.target:
        raise CliError(f"flash: --port must be a serial device, got {args.target!r}")
    if not Path(args.target).exists():
        raise CliError(f"no such port: {args.target} (is the board plugged in?)", EXIT_TARGET)
    elf = opt.elf_path(args)
    try:
        build_hash.of_elf(elf)
    except build_hash.BuildHashError as e:
        raise CliError(f"--elf: {elf}: {e}") from None
    try:
        done = flash(elf, args.target, args.timeout)
    except FlashError as e:
        raise CliError(str(e), EXIT_TARGET) from None
    print(f"flashed {elf}: {done.bytes} bytes written and verified in {done.seconds:.2f} s")
    want, slot = build_hash.of_elf(elf)
    try:
        with open_target(args.target, timeout=1.0) as c:
            ident = c.request("IDENT")
            runs = c.request("QH_BOARD_INFO")["build_hash"]
    except MspError as e:
        raise CliError(f"flashed, but the board does not answer: {e}", EXIT_TARGET) from None
    if slot != want:
        warn(f"{elf} carries no build hash (not built by `quadhil build`): the board answers "
             f"IDENT, but which image it runs cannot be confirmed")
    elif runs != want:
        raise CliError(f"the board runs build {runs:08x}, not the flashed {want:08x}",
                       EXIT_FAIL)
    print(f"board runs it: MSP IDENT version {ident['version']}, build {runs:08x}")
    return 0
