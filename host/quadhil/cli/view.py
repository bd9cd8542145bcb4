"""`quadhil view`: the emulated closed loop paced at real time with the live web view attached,
and the pieces that attach the view to other commands (`add_view_options`, `attach`).

Every control of the page is also a console command read from stdin while the run flies, one
per line (`help` lists them), so a terminal or a script can do whatever the page can."""

from __future__ import annotations

import math
import sys
import threading
from dataclasses import replace
from pathlib import Path

from quadhil import axes

FOREVER_S = 24 * 3600.0     # "until Ctrl-C": a day of emulated flight
STEP_LEAD_S = 1.0           # scenario.step's hover before the step

CONSOLE_HELP = """console commands (angles in deg, lengths in m, z down):
  arm | disarm
  setpoint [mode=attitude|position] [x=M] [y=M] [z=M] [roll=DEG] [pitch=DEG] [yaw=DEG]
  step AXIS [SIZE]                 the paper's step on roll|pitch|yaw|x|y|z (z: a climb)
  step hold                        back to the hover: position mode at the origin
  gains                            read every loop's gains from the board
  gains LOOP NAME=VALUE... [save]  write one loop (unnamed gains: the board's last reading)
  save                             write the board's gains to EEPROM
  record [PATH] | record stop      start (default path next to the run log) / stop a log"""


def add_view_options(parser, switch: bool = True) -> None:
    """The view's options. With `switch` (for another command, e.g. `sim`) they are --view plus
    --view-bind, --view-port, ... so they cannot clash with that command's own --port; without,
    for `quadhil view`, plain --bind, --port, --token, --rate."""
    pre = "--view-" if switch else "--"
    g = parser.add_argument_group("live view")
    if switch:
        g.add_argument("--view", action="store_true", help="serve the live web view of the run")
    g.add_argument(pre + "bind", dest="view_bind", default="127.0.0.1",
                   help="address to serve on (default loopback only; others need a token)")
    g.add_argument(pre + "port", dest="view_port", type=int, default=0,
                   help="port (default 0: a free one, printed)")
    g.add_argument(pre + "token", dest="view_token",
                   help="secret every request must carry as ?token=...")
    g.add_argument(pre + "rate", dest="view_rate", type=float, default=30.0,
                   help="samples per second sent to the page, 20-60 (default 30)")
    g.add_argument("--no-browser", action="store_true", help="do not open a web browser")


def attach(args, channel):
    """Start the view of `channel` as the options ask; None when --view was not given."""
    if not getattr(args, "view", True):
        return None
    from quadhil.cli import CliError
    from quadhil.view import ViewError, start_view
    try:
        view = start_view(channel, bind=args.view_bind, port=args.view_port,
                          token=args.view_token, open_browser=not args.no_browser,
                          rate_hz=args.view_rate)
    except ViewError as e:
        raise CliError(str(e)) from None
    print(f"live view: {view.url}", flush=True)
    return view


# --- console --------------------------------------------------------------------------------

def _assignments(words: list[str]) -> dict[str, str]:
    out = {}
    for w in words:
        key, sep, value = w.partition("=")
        if not sep or not key:
            raise ValueError(f"expected NAME=VALUE, got {w!r}")
        out[key] = value
    return out


def _deg_to_rad(args: dict) -> dict:
    return {k: (math.radians(float(v)) if k in ("roll", "pitch", "yaw") else v)
            for k, v in args.items()}


def parse_console(line: str, known_gains: dict) -> tuple[str, dict]:
    """A console line -> (command kind, arguments in SI), for view.commands.check."""
    from quadhil.scenario import Setpoint
    cmd, *rest = line.split()
    simple = {"arm": "arm", "disarm": "disarm", "save": "save_gains", "help": "help"}
    if cmd in simple and not rest:
        return simple[cmd], {}
    if cmd == "setpoint":
        return "setpoint", _deg_to_rad(_assignments(rest))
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
            raise ValueError(f"no gains read for loop {loop!r} yet: run `gains` first")
        return "set_gains", {**known_gains[loop], **changes, "loop": loop, "save": save}
    if cmd == "record" and not rest:
        return "record_start", {}
    if cmd == "record" and rest == ["stop"]:
        return "record_stop", {}
    if cmd == "record" and len(rest) == 1:
        return "record_start", {"path": rest[0]}
    raise ValueError(f"cannot read {line!r}; `help` lists the commands")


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
    from quadhil.cli import print_gains
    what = f"{reply['kind']} #{reply['id']}: " + ("ok" if reply["ok"] else "failed")
    detail = {k: v for k, v in reply.items() if k not in ("id", "kind", "ok", "gains")}
    print(what, *(f"{k}={v}" for k, v in detail.items()), flush=True)
    if reply["ok"] and reply["kind"] == "get_gains":
        print_gains(reply["gains"])


# --- the command ------------------------------------------------------------------------------

def register(subparsers) -> None:
    p = subparsers.add_parser("view", help="emulated closed loop at real time, with the live "
                                           "web view and a console on stdin")
    p.add_argument("--axis", default="hover",
                   choices=["hover", "roll", "pitch", "yaw", "x", "y", "z"],
                   help="fly a hover (default) or the paper's step on this axis, then hold")
    p.add_argument("--size", type=float, help="step size: deg for roll/pitch/yaw, m for x/y/z")
    p.add_argument("--duration", type=float,
                   help="stop after this many s of flight (emulated; default: at Ctrl-C)")
    p.add_argument("--speed", type=float, default=1.0, help="pace at this x real time (default 1)")
    p.add_argument("--elf", help="firmware ELF (default: the PlatformIO build output)")
    p.add_argument("--out", default="runs", help="folder for the run log and recordings")
    add_view_options(p, switch=False)
    # What cli.scenario_from_args reads: an undisturbed rig.
    p.set_defaults(name=None, dof=None, seed=0, wind="0,0,0", gust=0.0, lc_noise=0.0,
                   lc_bias="0,0,0,0,0,0", latency=0.0, jitter=0.0, drop=0.0)


def cmd_view(args) -> int:
    from quadhil.cli import EXIT_FAIL, CliError, scenario_from_args
    from quadhil.loop.live import LiveChannel
    from quadhil.loop.lockstep import LockstepRun, RunError
    from quadhil.pio import firmware_elf_path
    if args.speed <= 0:
        raise CliError("--speed must be > 0")
    lead = 0.0 if args.axis == "hover" else STEP_LEAD_S
    duration = args.duration or FOREVER_S
    if duration <= lead:
        raise CliError(f"--duration must exceed the {lead:g} s hover before the step")
    args.window = duration - lead
    scenario = scenario_from_args(args)
    channel = LiveChannel()
    channel.meta = {"scenario": scenario.name, "pace": args.speed}
    elf = Path(args.elf) if args.elf else firmware_elf_path()
    try:
        run = LockstepRun(elf, scenario, Path(args.out) / f"view-{scenario.name}.csv",
                          live=channel, pace=args.speed)
    except RunError as e:
        raise CliError(str(e), EXIT_FAIL) from None
    view = attach(args, channel)
    view.listeners.append(print_reply)
    threading.Thread(target=console, args=(view, sys.stdin), daemon=True).start()
    try:
        run.run()
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    except RunError as e:
        raise CliError(str(e), EXIT_FAIL) from None
    finally:
        view.close()
    print(f"log: {run.log.path}")
    return 0


COMMANDS = {"view": cmd_view}
