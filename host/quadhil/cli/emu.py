"""`quadhil emu`: the firmware free-running at real time under the emulator, its MSP port on a
pty and/or TCP, optionally streaming its clamped rig's load-cell wrench for `quadhil hil`; with
--bootloader, the board as it ships: the Mega's stk500v2 bootloader at the reset vector, reset by
every open of the pty, ready for avrdude."""

from __future__ import annotations

import ipaddress
from pathlib import Path

from quadhil.board import config
from quadhil.board.image import DEFAULT_EEPROM_HELP
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import warn
from quadhil.cli.values import HostPort, IPv4, Number, PtyLink

LOADCELL_SLICE_S = 0.002        # wall seconds between load-cell readings of the motors
# The MPU-6050 on a desk: white noise of the order of the chip's datasheet figures (its gyro's
# 0.005 deg/s/sqrt(Hz) and accelerometer's 400 ug/sqrt(Hz) over its default bandwidth).
DESK_NOISE = (0.002, 0.04)      # rad/s, m/s^2
AT_REST = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))   # rates, acc, level
SLICE_S = 0.01                  # wall seconds between IMU samples set without a load cell
DAY_S = 24 * 3600.0


def register(sub) -> None:
    e = sub.add_parser("emu", help="free-running emulated board on a pty and/or TCP port")
    opt.add_elf_option(e)
    e.add_argument("--tcp", type=Number("--tcp", 0, 65535, integer=True), metavar="PORT",
                   help="also serve MSP on this TCP port (0 picks a free one)")
    e.add_argument("--bind", default="127.0.0.1", type=IPv4("--bind"),
                   help="address of the MSP TCP port (default loopback only)")
    e.add_argument("--allow-remote", action="store_true",
                   help="allow --bind to a non-loopback address")
    e.add_argument("--no-pty", action="store_true", help="no pty: TCP only")
    e.add_argument("--speed", type=opt.SPEED, default=1.0,
                   help="pace at this x real time (default 1)")
    e.add_argument("--duration", type=Number("--duration", 0, DAY_S, lo_open=True, unit="s"),
                   help="stop after this many wall seconds, at most a day (default: at Ctrl-C)")
    opt.add_eeprom_option(e, f"EEPROM file (default {DEFAULT_EEPROM_HELP})")
    e.add_argument("--pty-link", type=PtyLink("--pty-link"),
                   help="also make this symlink to the pty")
    b = e.add_argument_group("bootloader")
    b.add_argument("--bootloader", action="store_true",
                   help="run the Arduino Mega's stk500v2 bootloader at the boot-section reset "
                        "vector, as the board's fuses select; opening the pty resets the board")
    b.add_argument("--erase", action="store_true",
                   help="with --bootloader: the application flash erased (a board to flash)")
    b.add_argument("--no-reset", action="store_true",
                   help="with --bootloader: opening the pty does not reset the board")
    e.add_argument("--seed", type=Number("--seed", 0, 2**64 - 1, integer=True), default=0,
                   help="seed of the IMU's and the barometer's noise (default 0)")
    e.add_argument("--vbat", type=Number("--vbat", 0, 25.5, unit="V"), default=12.6,
                   help="battery voltage with the motors stopped, read by the firmware on its "
                        "divider (default 12.6: a charged 3S pack)")
    e.add_argument("--vbat-sag", type=Number("--vbat-sag", 0, 25.5, unit="V"), default=1.0,
                   help="its drop at full throttle on all motors (default 1)")
    e.add_argument("--loadcell-udp", metavar="HOST:PORT", type=HostPort("--loadcell-udp"),
                   help="stream the clamped rig's load-cell wrench there (for `quadhil hil`)")
    e.set_defaults(func=cmd_emu)


def cmd_emu(args) -> int:
    from quadhil.emulator import BOOTLOADER_HEX, serve_cli
    from quadhil.vehicle.rig import ClampedRigStream
    from quadhil.vehicle.sensors import BaroModel, ImuModel
    if not ipaddress.IPv4Address(args.bind).is_loopback and not args.allow_remote:
        raise CliError("MSP has no authentication and can arm motors and change gains: "
                       f"binding {args.bind} needs --allow-remote")
    if args.no_pty and args.tcp is None:
        raise CliError("--no-pty needs --tcp: the board must be reachable somehow")
    if (args.erase or args.no_reset) and not args.bootloader:
        raise CliError(f"{'--erase' if args.erase else '--no-reset'} needs --bootloader")
    if args.erase and args.elf:
        raise CliError("--erase and --elf exclude each other: the application is erased")
    elf = None if args.erase else opt.elf_path(args)
    eeprom = opt.emu_eeprom(args.eeprom)
    eeprom.parent.mkdir(parents=True, exist_ok=True)
    if elf:
        # The firmware's verdict on the image, before serving (a boot costs ~10 ms of wall time).
        with opt.open_target("emu", 0.5, elf, eeprom) as board:
            if message := config.not_loaded_warning(board):
                warn(message)
    kw = {"mpu6050": True, "ms5611": True, "battery": (args.vbat, args.vbat_sag)}
    if args.bootloader:
        if not Path(BOOTLOADER_HEX).is_file():
            raise CliError(f"--bootloader: {BOOTLOADER_HEX} is missing: install the Debian "
                           f"package arduino-core-avr")
        # The heartbeat is the ELF's; a flashed image need not have it where the ELF did.
        kw |= {"bootloader_hex": BOOTLOADER_HEX, "reset_on_open": not args.no_reset,
               "heartbeat_ms": 0}
    rig = ClampedRigStream(args.loadcell_udp) if args.loadcell_udp else None
    if rig:
        print(f"load cell: udp://{rig.address[0]}:{rig.address[1]}", flush=True)
    imu = ImuModel(*DESK_NOISE, seed=args.seed)
    baro = BaroModel(seed=args.seed)      # at rest on the field: its pressure and noise

    def on_slice(emu):
        emu.mpu6050_set(*imu.measure(*AT_REST), imu.temp_c)
        emu.ms5611_set(baro.measure(0.0), baro.temp_c)
        if rig:
            rig.on_slice(emu)

    try:
        return serve_cli(elf, pty=not args.no_pty, tcp_port=args.tcp, bind=args.bind,
                         realtime_factor=args.speed, duration=args.duration,
                         pty_link=args.pty_link, eeprom_path=str(eeprom), on_slice=on_slice,
                         slice_s=LOADCELL_SLICE_S if rig else SLICE_S, **kw)
    finally:
        if rig:
            rig.close()
