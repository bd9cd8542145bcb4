"""`quadhil view`: the emulated closed loop paced at real time with the live web view attached,
and its console.

Every control of the page is also a console command read from stdin while the run flies, one
per line (`help` lists them), so a terminal or a script can do whatever the page can."""

from __future__ import annotations

import sys
import threading
from dataclasses import replace
from pathlib import Path

from quadhil import axes
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import print_gains
from quadhil.cli.values import Number
from quadhil.scenario import Setpoint
from quadhil.errors import InputError

FOREVER_S = 24 * 3600.0     # "until Ctrl-C": a day of emulated flight
STEP_LEAD_S = 1.0           # scenario.step's hover before the step

CONSOLE_HELP = f"""console commands (angles in deg, lengths in m, z down):
  arm | disarm
  setpoint [mode=attitude|position] [x=M] [y=M] [z=M] [roll=DEG] [pitch=DEG] [yaw=DEG]
  step AXIS [SIZE]                 the paper's step on {'|'.join(axes.NAMES)} (z: a climb)
  step hold                        back to the hover: position mode at the origin
  gains                            read every loop's gains from the board
  gains LOOP NAME=VALUE... [save]  write one loop (unnamed gains: the board's last reading)
  save                             write the board's gains to EEPROM
  record [PATH] | record stop      start (default path next to the run log) / stop a log"""


def register(sub) -> None:
    p = sub.add_parser("view", help="emulated closed loop at real time, with the live "
                                    "web view and a console on stdin")
    p.add_argument("--axis", default=opt.HOVER, choices=opt.RUN_AXES,
                   help="fly a hover (default) or the paper's step on this axis, then hold")
    opt.add_step_options(p, window=False)
    p.add_argument("--duration", type=Number("--duration", 0, FOREVER_S, lo_open=True, unit="s"),
                   help="stop after this many s of flight, at most a day (emulated; default: "
                        "at Ctrl-C)")
    p.add_argument("--speed", type=opt.SPEED, default=1.0,
                   help="pace at this x real time (default 1)")
    opt.add_elf_option(p)
    opt.add_board_image_options(p)
    opt.add_out_option(p, "folder for the run log and recordings (default: runs)",
                       default="runs")
    opt.add_view_options(p, switch=False)
    p.set_defaults(func=cmd_view)


# --- console --------------------------------------------------------------------------------

def _assignments(words: list[str]) -> dict[str, str]:
    out = {}
    for w in words:
        key, sep, value = w.partition("=")
        if not sep or not key:
            raise InputError(f"expected NAME=VALUE, got {w!r}")
        out[key] = value
    return out


def _angles_in_si(args: dict) -> dict:
    return {k: (axes.AXES[k].from_display(float(v)) if k in axes.ANGLE_AXES else v)
            for k, v in args.items()}


def parse_console(line: str, known_gains: dict) -> tuple[str, dict]:
    """A console line -> (command kind, arguments in SI), for view.commands.check."""
    cmd, *rest = line.split()
    simple = {"arm": "arm", "disarm": "disarm", "save": "save_gains", "help": "help"}
    if cmd in simple and not rest:
        return simple[cmd], {}
    if cmd == "setpoint":
        return "setpoint", _angles_in_si(_assignments(rest))
    if cmd == "step" and rest == ["hold"]:
        return "setpoint", vars(Setpoint(mode="position"))
    if cmd == "step" and 1 <= len(rest) <= 2 and rest[0] in axes.AXES:
        axis = axes.AXES[rest[0]]
        size = axis.from_display(float(rest[1])) if len(rest) == 2 else axis.step_size
        # As the page and `quadhil sim --axis`: the hold setpoint with one axis moved.
        return "setpoint", vars(replace(Setpoint(mode=axis.mode),
                                        **{axis.name: -size if axis.name == "z" else size}))
    if cmd == "gains" and not rest:
        return "get_gains", {}
    if cmd == "gains":
        loop, words = rest[0], rest[1:]
        save = "save" in words
        changes = _assignments([w for w in words if w != "save"])
        if loop not in known_gains:
            raise InputError(f"no gains read for loop {loop!r} yet: run `gains` first")
        return "set_gains", {**known_gains[loop], **changes, "loop": loop, "save": save}
    if cmd == "record" and not rest:
        return "record_start", {}
    if cmd == "record" and rest == ["stop"]:
        return "record_stop", {}
    if cmd == "record" and len(rest) == 1:
        return "record_start", {"path": rest[0]}
    raise InputError(f"cannot read {line!r}; `help` lists the commands")


def console(view, lines) -> None:
    for line in map(str.strip, lines):
        if not line:
            continue
        try:
            kind, args = parse_console(line, view.state["gains"])
            if kind == "help":
                print(CONSOLE_HELP, flush=True)
            else:
                print(f"{kind} #{view.submit(kind, args)} sent", flush=True)
        except ValueError as e:
            print(f"console: {e}", flush=True)


def print_reply(reply: dict) -> None:
    what = f"{reply['kind']} #{reply['id']}: " + ("ok" if reply["ok"] else "failed")
    detail = {k: v for k, v in reply.items() if k not in ("id", "kind", "ok", "gains")}
    print(what, *(f"{k}={v}" for k, v in detail.items()), flush=True)
    if reply["ok"] and reply["kind"] == "get_gains":
        print_gains(reply["gains"])


# --- the command ------------------------------------------------------------------------------

def cmd_view(args) -> int:
    from quadhil.loop.lockstep import LockstepRun
    lead = 0.0 if args.axis == opt.HOVER else STEP_LEAD_S
    duration = args.duration or FOREVER_S
    if duration <= lead:
        raise CliError(f"--duration must exceed the {lead:g} s hover before the step")
    # --duration is how long the view flies, the step's tail included
    scenario = opt.build_scenario(args.axis, size=args.size, window=duration - lead,
                                  bounded=False).with_(duration=duration)
    channel = opt.live_channel(args, scenario=scenario.name, pace=args.speed)
    elf, board = opt.elf_path(args), opt.board_image(args)
    view = opt.attach_view(args, channel)       # first: a refused view option leaves no run
    try:
        run = LockstepRun(elf, scenario, Path(args.out) / f"view-{scenario.name}.csv",
                          live=channel, pace=args.speed, board=board)
        view.listeners.append(print_reply)
        threading.Thread(target=console, args=(view, sys.stdin), daemon=True).start()
        try:
            run.run()
        except KeyboardInterrupt:               # the way a view run ends
            print("stopped", file=sys.stderr)
    finally:
        view.close()
    print(f"log: {run.log.path}")
    return 0
