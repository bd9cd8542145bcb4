"""`quadhil build` and `quadhil flash`: the firmware with PlatformIO."""

from __future__ import annotations

import subprocess
from pathlib import Path

from quadhil.cli.errors import EXIT_TARGET, CliError
from quadhil.cli.values import Number, Target
from quadhil.pio import PioError, run_pio

ENV = "megaatmega2560"


def register(sub) -> None:
    b = sub.add_parser("build", help=f"build the firmware (PlatformIO env {ENV})")
    b.set_defaults(func=cmd_build)

    f = sub.add_parser("flash", help="flash the firmware to a board")
    f.add_argument("--target", required=True, type=Target("--target"),
                   help="the board's serial device, e.g. /dev/ttyACM0 (not socket:// or emu: "
                        "the bootloader needs the device)")
    f.add_argument("--timeout", type=Number("--timeout", 0, 3600, lo_open=True, unit="s"),
                   default=120.0, help="give up the upload after this many s (default 120)")
    f.set_defaults(func=cmd_flash)


def cmd_build(args) -> int:
    run_pio(["run", "-e", ENV])
    return 0


def cmd_flash(args) -> int:
    if args.target == "emu" or "://" in args.target:
        raise CliError(f"flash: --target must be a serial device, got {args.target!r}")
    if not Path(args.target).exists():
        raise CliError(f"no such port: {args.target} (is the board plugged in?)", EXIT_TARGET)
    try:
        run_pio(["run", "-e", ENV, "-t", "upload", "--upload-port", args.target],
                timeout=args.timeout)
    except (PioError, subprocess.TimeoutExpired) as e:
        raise CliError(f"flashing {args.target} failed: {e}", EXIT_TARGET) from None
    return 0
