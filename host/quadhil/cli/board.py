"""`quadhil pid`, `quadhil config` and `quadhil traj`: a board's gains, configuration and
preprogrammed trajectory over MSP, on any target."""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import struct
from pathlib import Path

from quadhil import axes, protocol
from quadhil import scenario as sc
from quadhil.board import config, gain_file, lock
from quadhil.board import trajectory as tr
from quadhil.board.gains import GAIN_KEYS, LOOPS, read_gains, write_gains
from quadhil.board.msp import ErrorFrame, MspError
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import emit, print_gains, warn

YAW = axes.get("yaw")
TRAJ_ACTIONS = ("upload", "download", "start", "stop", "clear", "save", "status")
PID_HELP = """\
  quadhil pid get [--json]                   every loop's gains, with units (JSON: a gain file)
  quadhil pid set LOOP kp=.. kd=.. [--save]  change some gains of one loop (checked first)
  quadhil pid save FILE                      write the board's gains to a gain file (JSON)
  quadhil pid load FILE [--save]             write a gain file's gains to the board, verified

On the emulated board (--target emu) a change without --save is lost when the command ends,
as on a real board that is power-cycled: the next command starts from the EEPROM image."""
WAYPOINT_COLUMNS = "t_s,x_m,y_m,z_m,yaw_deg"


def register(sub) -> None:
    d = sub.add_parser("pid", help="read, write and persist PID gains on a target; gain files",
                       description=PID_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    d.add_argument("action", choices=["get", "set", "save", "load"])
    d.add_argument("loop", nargs="?", metavar="LOOP|FILE",
                   help=f"set: the loop ({', '.join(LOOPS)}); save/load: the gain file")
    d.add_argument("values", nargs="*",
                   help="set: " + " ".join(f"{k}=.." for k in GAIN_KEYS))
    d.add_argument("--save", action="store_true",
                   help="set/load: also persist them in the board's EEPROM")
    d.set_defaults(func=cmd_pid)

    cf = sub.add_parser("config", help="read or set the board's config (state source, setpoint "
                                       "source, failsafe, telemetry port, motor limits)")
    cf.add_argument("action", choices=["get", "set"])
    cf.add_argument("values", nargs="*", help="set: NAME=VALUE, e.g. source=mocap "
                                              "setpoint_source=rc failsafe_ms=150")
    cf.add_argument("--save", action="store_true", help="set: also write to EEPROM")
    cf.set_defaults(func=cmd_config)

    lk = sub.add_parser("lock", help="the board's config lock: while on, every write of gains, "
                                     "config, trajectory or EEPROM is refused (and counted)")
    lk.add_argument("action", choices=["on", "off", "status"])
    lk.add_argument("--key", metavar="N",
                    help=f"on/off: the board's key, 1 .. {lock.KEY_MAX} (default ${lock.KEY_ENV}, "
                         "which keeps it out of the process list); `on` on an unlocked board "
                         "sets it")
    lk.set_defaults(func=cmd_lock)

    tj = sub.add_parser("traj", help="the board's preprogrammed trajectory table")
    tj.add_argument("action", choices=TRAJ_ACTIONS)
    tj.add_argument("file", nargs="?", help=f"upload: CSV of {WAYPOINT_COLUMNS}[,interp "
                                            f"{'|'.join(tr.INTERP)}]")
    tj.add_argument("--save", action="store_true", help="upload: also write to EEPROM")
    tj.set_defaults(func=cmd_traj)
    for p in (d, cf, lk, tj):
        opt.add_target_options(p)
        opt.add_json_option(p)


def cmd_lock(args) -> int:
    try:
        key = 0 if args.action == "status" else lock.key_from(args.key)
    except ValueError as e:
        raise CliError(f"lock {args.action}: {e}") from None
    with board_client(args) as c:
        try:
            r = c.request("QH_LOCK", {"lock": lock.MODES[args.action], "key": key})
        except ErrorFrame as e:
            s = lock.status(c)
            if s["wait_ms"]:
                raise MspError(f"{e}: a wrong key ({s['bad_keys']} since boot); the board "
                               f"takes no key for {s['wait_ms']} ms") from None
            raise MspError(f"{e}: the board is armed") from None
        if args.action != "status":
            lock.remember(target_name(args), bool(r["locked"]))
    emit({"locked": bool(r["locked"]), "refused_writes": r["refused"],
          "bad_keys": r["bad_keys"], "wait_ms": r["wait_ms"]}, args.json, width=16)
    return 0


def target_name(args) -> str:
    """The board as the lock record names it: its device, or the emulated board's image."""
    if args.target == "emu":
        return f"emu:{opt.emu_eeprom(args.eeprom).resolve()}"
    return str(Path(args.target).resolve()) if Path(args.target).exists() else args.target


def refused_by_lock(client, e: Exception) -> Exception:
    """A refused write (an ErrorFrame, or a trajectory command the board refused) explained:
    the config lock, if it is on; else e itself."""
    try:
        locked = lock.status(client)["locked"]
    except MspError:
        return e
    if locked:
        return MspError(f"{e}: the board's config lock is on (`quadhil lock off` to allow it)")
    return e


@contextlib.contextmanager
def board_client(args):
    """The target's client; a refused request is explained if the config lock refused it."""
    with opt.open_client(args) as c:
        if message := config.not_loaded_warning(c):
            warn(message)
        try:
            if message := lock.cleared_warning(target_name(args), bool(lock.status(c)["locked"])):
                warn(message)
        except ErrorFrame:
            pass                        # not this firmware: no lock to check
        try:
            yield c
        except (ErrorFrame, tr.TrajectoryError) as e:
            raise refused_by_lock(c, e) from None


def save_eeprom(client) -> None:
    client.request("EEPROM_WRITE")
    print("saved to EEPROM")


# --- pid ---------------------------------------------------------------------------------------

def check_pid_args(args) -> None:
    if args.action == "set" and not (args.loop and args.values):
        raise CliError("pid set: give a loop and NAME=VALUE pairs")
    if args.action == "get" and (args.loop or args.values):
        raise CliError("pid get: takes no loop or values")
    if args.action in ("save", "load") and (not args.loop or args.values):
        raise CliError(f"pid {args.action}: give one gain FILE")
    if args.action == "set" and args.loop not in LOOPS:
        raise CliError(f"pid set: unknown loop {args.loop!r}; loops are {', '.join(LOOPS)}")
    if args.save and args.action not in ("set", "load"):
        raise CliError(f"pid {args.action}: --save applies to set and load")


def requested_changes(args) -> dict:
    """pid set's NAME=VALUE pairs, each in the firmware's range (checked before the board)."""
    changes = opt.parse_assignments(args.values, "pid set")
    try:
        return {k: gain_file.check_gain(args.loop, k, v) for k, v in changes.items()}
    except gain_file.GainFileError as e:
        raise CliError(f"pid set: {e}") from None


def read_file(path: str) -> dict:
    try:
        return gain_file.read(path)
    except gain_file.GainFileError as e:
        raise CliError(f"pid load: {e}") from None


def board_source(client, target: str) -> dict:
    """What a gain file records about the board it came from."""
    ident = client.request("IDENT")
    info = client.request("QH_BOARD_INFO")
    return {"target": target, "msp_version": ident["version"],
            "config_version": info["config_version"]}


def cmd_pid(args) -> int:
    check_pid_args(args)
    changes = requested_changes(args) if args.action == "set" else {}
    loaded = read_file(args.loop) if args.action == "load" else None
    with board_client(args) as c:
        if args.action == "get":
            gains = read_gains(c)
            if args.json:
                print(json.dumps(gain_file.document(gains), indent=2))
            else:
                print_gains(gains, show_units=True)
            return 0
        if args.action == "save":
            path = gain_file.write(args.loop, read_gains(c), board_source(c, args.target))
            print(f"gains of {len(LOOPS)} loops written to {path}")
            return 0
        if args.action == "set":
            g = {**read_gains(c)[args.loop], **changes}
            write_gains(c, args.loop, g)
            print_gains({args.loop: g}, show_units=True)
        else:
            for name, g in loaded.items():
                write_gains(c, name, g)
            print_gains(read_gains(c), show_units=True)
        persist(c, args)
    return 0


def persist(client, args, save: bool = True) -> None:
    """EEPROM_WRITE with --save (if `save`); else say what happens to the change."""
    if args.save and save:
        save_eeprom(client)
    elif args.save:
        return
    elif args.target == "emu":
        warn(f"not saved: the emulated board powers off when this command ends, so the change "
             f"is lost (add --save to keep it in {opt.emu_eeprom(args.eeprom)})")
    else:
        warn("not saved: the board keeps the change until it is reset (add --save to persist "
             "it in its EEPROM)")


# --- config ------------------------------------------------------------------------------------

def check_settings(items: list[str]) -> None:
    """Every setting checked before the board: its name, its value, and that it fits its field
    of QH_SET_CONFIG."""
    try:
        settings = config.apply_settings({}, items)
    except ValueError as e:
        raise CliError(f"config set: {e}") from None
    for f in protocol.load()["QH_SET_CONFIG"].inp.fields:
        try:
            if f.name in settings:
                struct.pack("<" + protocol.TYPE_CODES[f.type], settings[f.name])
        except struct.error:
            raise CliError(f"config set: {f.name}={settings[f.name]} does not fit the board's "
                           f"{f.type} field") from None


def cmd_config(args) -> int:
    if args.action == "get" and args.values:
        raise CliError("config get: takes no values")
    if args.action == "set" and not args.values:
        raise CliError("config set: give NAME=VALUE pairs")
    check_settings(args.values)
    with board_client(args) as c:
        cfg = c.request("QH_CONFIG")
        if args.action == "set":
            want = config.apply_settings(cfg, args.values)
            c.request("QH_SET_CONFIG", want)
            cfg = c.request("QH_CONFIG")
            if cfg != want:
                raise MspError(f"{args.target}: the board reports config {cfg} after "
                               f"QH_SET_CONFIG {want}")
            persist(c, args)
    emit(config.named(cfg), args.json, width=16)
    return 0


# --- traj --------------------------------------------------------------------------------------

def read_waypoints(path: str) -> list[tr.Waypoint]:
    """CSV rows t_s, x_m, y_m, z_m, yaw_deg[, interp]; a header line is allowed."""
    points = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:    # a BOM is no header
            for n, row in enumerate(csv.reader(f), 1):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    t, x, y, z, yaw = (float(v) for v in row[:5])
                except ValueError:
                    if n == 1 and sc.is_header(row):
                        continue
                    raise CliError(f"{path}: line {n}: expected {WAYPOINT_COLUMNS}[,interp], "
                                   f"got {','.join(row)}") from None
                interp = row[5].strip() if len(row) > 5 else "step"
                points.append(tr.Waypoint(t, x, y, z, YAW.from_display(yaw), interp))
    except OSError as e:
        raise CliError(f"cannot read {path}: {e}") from None
    except (UnicodeDecodeError, csv.Error):
        raise CliError(f"{path}: not a text CSV file of {WAYPOINT_COLUMNS}[,interp]") from None
    try:
        tr.validate(points)                 # the table the board would accept
    except tr.TrajectoryError as e:
        raise CliError(f"{path}: {e}") from None
    return points


def cmd_traj(args) -> int:
    if (args.action == "upload") != bool(args.file):
        raise CliError("traj upload: give the waypoint CSV" if args.action == "upload"
                       else f"traj {args.action}: takes no file")
    points = read_waypoints(args.file) if args.file else None
    with board_client(args) as c:
        if args.action == "upload":
            print(f"uploaded {tr.upload(c, points)} points")
            if args.save:
                tr.save(c)
                print("saved to EEPROM")
            else:
                persist(c, args, save=False)
        elif args.action == "download":
            print(f"{WAYPOINT_COLUMNS},interp")
            for p in tr.download(c):
                print(f"{p.t:g},{p.x:g},{p.y:g},{p.z:g},{YAW.display(p.yaw):.2f},{p.interp}")
        else:
            emit(getattr(tr, args.action)(c), args.json, width=16)
    return 0
