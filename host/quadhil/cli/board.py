"""`quadhil pid`, `quadhil config` and `quadhil traj`: a board's gains, configuration and
preprogrammed trajectory over MSP, on any target."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from quadhil import axes, protocol
from quadhil.board import trajectory as tr
from quadhil.board.gains import GAIN_KEYS, LOOPS, read_gains, write_gains
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import emit, print_gains

PROTO = protocol.load()
ENUMS = {k: PROTO.enum(k) for k in ("source", "setpoint_source")}
ENUM_NAMES = {k: {v: n for n, v in e.items()} for k, e in ENUMS.items()}
YAW = axes.get("yaw")
TRAJ_ACTIONS = ("upload", "download", "start", "stop", "clear", "save", "status")
WAYPOINT_COLUMNS = "t_s,x_m,y_m,z_m,yaw_deg"


def register(sub) -> None:
    d = sub.add_parser("pid", help="read, write and persist PID gains on a target")
    d.add_argument("action", choices=["get", "set", "save", "load"])
    d.add_argument("loop", nargs="?", help=f"set: loop name ({', '.join(LOOPS)})")
    d.add_argument("values", nargs="*",
                   help="set: " + " ".join(f"{k}=.." for k in GAIN_KEYS))
    d.add_argument("--file", help="load: JSON file as written by `pid get --json`")
    d.add_argument("--save", action="store_true", help="set/load: also write to EEPROM")
    d.set_defaults(func=cmd_pid)

    cf = sub.add_parser("config", help="read or set the board's config (state source, setpoint "
                                       "source, failsafe, telemetry port, motor limits)")
    cf.add_argument("action", choices=["get", "set"])
    cf.add_argument("values", nargs="*", help="set: NAME=VALUE, e.g. source=mocap "
                                              "setpoint_source=rc failsafe_ms=150")
    cf.add_argument("--save", action="store_true", help="set: also write to EEPROM")
    cf.set_defaults(func=cmd_config)

    tj = sub.add_parser("traj", help="the board's preprogrammed trajectory table")
    tj.add_argument("action", choices=TRAJ_ACTIONS)
    tj.add_argument("file", nargs="?", help=f"upload: CSV of {WAYPOINT_COLUMNS}[,interp "
                                            f"{'|'.join(tr.INTERP)}]")
    tj.add_argument("--save", action="store_true", help="upload: also write to EEPROM")
    tj.set_defaults(func=cmd_traj)
    for p in (d, cf, tj):
        opt.add_target_options(p)
        opt.add_json_option(p)


def save_eeprom(client) -> None:
    client.request("EEPROM_WRITE")
    print("saved to EEPROM")


# --- pid ---------------------------------------------------------------------------------------

def read_gain_file(path: str) -> dict:
    """A `pid get --json` file: every gain of each loop it names."""
    try:
        gains = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CliError(f"pid load: cannot read {path}: {e}") from None
    ok = isinstance(gains, dict) and all(
        loop in LOOPS and isinstance(g, dict) and set(g) == set(GAIN_KEYS)
        and all(isinstance(v, (int, float)) for v in g.values()) for loop, g in gains.items())
    if not ok:
        raise CliError(f"pid load: {path}: expected {{LOOP: {{{', '.join(GAIN_KEYS)}}}}} with "
                       f"LOOP from {', '.join(LOOPS)}, as `pid get --json` writes")
    return gains


def check_pid_args(args) -> None:
    if args.action == "set" and not (args.loop and args.values):
        raise CliError("pid set: give a loop and NAME=VALUE pairs")
    if args.action != "set" and (args.loop or args.values):
        raise CliError(f"pid {args.action}: takes no loop or values")
    if args.action == "load" and not args.file:
        raise CliError("pid load: give --file")
    if args.loop and args.loop not in LOOPS:
        raise CliError(f"pid set: unknown loop {args.loop!r}; loops are {', '.join(LOOPS)}")


def cmd_pid(args) -> int:
    check_pid_args(args)
    changes = opt.parse_assignments(args.values, "pid set")
    bad = set(changes) - set(GAIN_KEYS)
    if bad:
        raise CliError(f"pid set: unknown gain(s) {', '.join(sorted(bad))}; "
                       f"use {', '.join(GAIN_KEYS)}")
    gains = read_gain_file(args.file) if args.action == "load" else None
    with opt.open_client(args) as c:
        if args.action == "get":
            gains = read_gains(c)
            if args.json:
                print(json.dumps(gains, indent=2))
            else:
                print_gains(gains)
            return 0
        if args.action == "set":
            g = {**read_gains(c)[args.loop], **changes}
            write_gains(c, args.loop, g)
            print_gains({args.loop: g})
        elif args.action == "load":
            for name, g in gains.items():
                write_gains(c, name, g)
            print_gains(read_gains(c))
        if args.save or args.action == "save":
            save_eeprom(c)
    return 0


# --- config ------------------------------------------------------------------------------------

def config_changes(items: list[str]) -> dict[str, int]:
    fields = [f.name for f in PROTO["QH_SET_CONFIG"].inp.fields]
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or key not in fields:
            raise CliError(f"config set: expected NAME=VALUE with NAME one of "
                           f"{', '.join(fields)}, got {item!r}")
        if key in ENUMS:
            if value not in ENUMS[key]:
                raise CliError(f"config set: {key} must be one of "
                               f"{', '.join(ENUMS[key])}, not {value!r}")
            out[key] = ENUMS[key][value]
        elif not value.isdigit():
            raise CliError(f"config set: {key} needs a whole number, got {value!r}")
        else:
            out[key] = int(value)
    return out


def cmd_config(args) -> int:
    if args.action == "get" and args.values:
        raise CliError("config get: takes no values")
    if args.action == "set" and not args.values:
        raise CliError("config set: give NAME=VALUE pairs")
    changes = config_changes(args.values)
    with opt.open_client(args) as c:
        cfg = c.request("QH_CONFIG")
        if args.action == "set":
            c.request("QH_SET_CONFIG", {**cfg, **changes})
            cfg = c.request("QH_CONFIG")
            if args.save:
                save_eeprom(c)
    emit({k: ENUM_NAMES[k].get(v, v) if k in ENUM_NAMES else v for k, v in cfg.items()},
         args.json, width=16)
    return 0


# --- traj --------------------------------------------------------------------------------------

def read_waypoints(path: str) -> list[tr.Waypoint]:
    """CSV rows t_s, x_m, y_m, z_m, yaw_deg[, interp]; a header line is allowed."""
    points = []
    try:
        with open(path, newline="") as f:
            for n, row in enumerate(csv.reader(f), 1):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    t, x, y, z, yaw = (float(v) for v in row[:5])
                except ValueError:
                    if n == 1:
                        continue            # header
                    raise CliError(f"{path}: line {n}: expected {WAYPOINT_COLUMNS}[,interp], "
                                   f"got {','.join(row)}") from None
                interp = row[5].strip() if len(row) > 5 else "step"
                points.append(tr.Waypoint(t, x, y, z, YAW.from_display(yaw), interp))
    except OSError as e:
        raise CliError(f"cannot read {path}: {e}") from None
    return points


def cmd_traj(args) -> int:
    if (args.action == "upload") != bool(args.file):
        raise CliError("traj upload: give the waypoint CSV" if args.action == "upload"
                       else f"traj {args.action}: takes no file")
    points = read_waypoints(args.file) if args.file else None
    with opt.open_client(args) as c:
        if args.action == "upload":
            print(f"uploaded {tr.upload(c, points)} points")
            if args.save:
                tr.save(c)
                print("saved to EEPROM")
        elif args.action == "download":
            print(f"{WAYPOINT_COLUMNS},interp")
            for p in tr.download(c):
                print(f"{p.t:g},{p.x:g},{p.y:g},{p.z:g},{YAW.display(p.yaw):.2f},{p.interp}")
        else:
            emit(getattr(tr, args.action)(c), args.json, width=16)
    return 0
