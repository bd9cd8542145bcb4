"""`quadhil emu`: the firmware free-running at real time under the emulator, its MSP port on a
pty and/or TCP, optionally streaming its clamped rig's load-cell wrench for `quadhil hil`."""

from __future__ import annotations

from quadhil.board import config
from quadhil.board.image import DEFAULT_EEPROM
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import warn
from quadhil.emulator import serve_cli
from quadhil.vehicle.loadcell import ClampedRigStream

LOOPBACK = ("127.0.0.1", "localhost")
LOADCELL_SLICE_S = 0.002        # wall seconds between load-cell readings of the motors


def register(sub) -> None:
    e = sub.add_parser("emu", help="free-running emulated board on a pty and/or TCP port")
    opt.add_elf_option(e)
    e.add_argument("--tcp", type=int, default=None, metavar="PORT",
                   help="also serve MSP on this TCP port (0 picks a free one)")
    e.add_argument("--bind", default="127.0.0.1",
                   help="address of the MSP TCP port (default loopback only)")
    e.add_argument("--allow-remote", action="store_true",
                   help="allow --bind to a non-loopback address")
    e.add_argument("--no-pty", action="store_true", help="no pty: TCP only")
    e.add_argument("--speed", type=float, default=1.0,
                   help="pace at this x real time (default 1)")
    e.add_argument("--duration", type=float, help="stop after this many wall seconds")
    e.add_argument("--eeprom", help=f"EEPROM file (default {DEFAULT_EEPROM})")
    e.add_argument("--pty-link", help="also make this symlink to the pty")
    e.add_argument("--loadcell-udp", metavar="HOST:PORT",
                   help="stream the clamped rig's load-cell wrench there (for `quadhil hil`)")
    e.set_defaults(func=cmd_emu)


def parse_hostport(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise CliError(f"{what}: expected HOST:PORT, got {text!r}")
    return host or "127.0.0.1", int(port)


def cmd_emu(args) -> int:
    if args.bind not in LOOPBACK and not args.allow_remote:
        raise CliError("MSP has no authentication and can arm motors and change gains: "
                       f"binding {args.bind} needs --allow-remote")
    if args.tcp is not None and not 0 <= args.tcp < 65536:
        raise CliError(f"--tcp: a port 0-65535, got {args.tcp}")
    if args.no_pty and args.tcp is None:
        raise CliError("--no-pty needs --tcp: the board must be reachable somehow")
    if not args.speed > 0:
        raise CliError(f"--speed must be > 0, got {args.speed}")
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0 s, got {args.duration}")
    elf = opt.elf_path(args)
    eeprom = opt.emu_eeprom(args.eeprom)
    eeprom.parent.mkdir(parents=True, exist_ok=True)
    # The firmware's verdict on the image, before serving (a boot costs ~10 ms of wall time).
    with opt.open_target("emu", 0.5, elf, eeprom) as board:
        if message := config.not_loaded_warning(board):
            warn(message)
    rig = None
    kw = {}
    if args.loadcell_udp:
        rig = ClampedRigStream(parse_hostport(args.loadcell_udp, "--loadcell-udp"))
        kw = {"on_slice": rig.on_slice, "slice_s": LOADCELL_SLICE_S}
        print(f"load cell: udp://{rig.address[0]}:{rig.address[1]}", flush=True)
    try:
        return serve_cli(elf, pty=not args.no_pty, tcp_port=args.tcp, bind=args.bind,
                         realtime_factor=args.speed, duration=args.duration,
                         pty_link=args.pty_link, eeprom_path=str(eeprom), **kw)
    finally:
        if rig:
            rig.close()
