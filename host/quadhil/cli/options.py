"""The options several commands share, each declared once here, and the functions that turn what
was typed into what the runs take: the step (axis, size, window), the plant, the disturbances,
the target board, the live view, --out and --json. Each value is checked as it is parsed (the
types in values.py), what depends on several options before any work; a bad value raises a
CliError that names the option, so it gets the same message and exit status on every command
that has it."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from quadhil import axes, protocol
from quadhil import scenario as sc
from quadhil.scenario import DOF_LETTERS
from quadhil.board.client import MspClient
from quadhil.board.client import open_target as open_board
from quadhil.board import gain_file, image
from quadhil.board.image import DEFAULT_EEPROM_HELP, BoardImage, default_eeprom_path
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, CliError
from quadhil.cli.values import (EepromImage, Firmware, InputFile, Number, OutputDir, OutputFile,
                                Quantity,
                                Target, Vector)
from quadhil.loop.live import LiveChannel
from quadhil.pio import firmware_elf

HOVER = "hover"
RUN_AXES = (*axes.NAMES, HOVER)         # what a run flies: a step on one axis, or a hover
MAX_FLIGHT_S = 3600.0       # the longest run: an hour of emulated flight
FORCE_MAX = 100.0           # disturbance forces and moments, N and N m: 8x the vehicle's weight
# A lockstep run's pace; beyond what the machine reaches it is as fast as possible.
SPEED = Number("--speed", 0, 1000, lo_open=True, unit="x real time")
# The view server's own range (view.server.RATE_RANGE, which loads aiohttp), checked at parse.
VIEW_RATE = Number("--view-rate", 20, 60, unit="samples/s")


def _per_axis(value) -> str:
    """'deg for roll/pitch/yaw, m for x/y/z': a property of the axis table, grouped."""
    groups: dict[str, list[str]] = {}
    for name, axis in axes.AXES.items():
        groups.setdefault(value(axis), []).append(name)
    return ", ".join(f"{v} for {'/'.join(names)}" for v, names in groups.items())


UNITS = _per_axis(lambda a: a.unit)
WINDOWS = _per_axis(lambda a: f"{a.window_s:g} s")


# --- values typed on the command line --------------------------------------------------------

def parse_assignments(items: list[str], what: str) -> dict[str, float]:
    """NAME=NUMBER items -> dict, naming the bad item; the numbers finite."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key.strip()] = float(value)
        except ValueError:
            raise CliError(f"{what}: expected NAME=NUMBER, got {item!r}") from None
        if not math.isfinite(out[key.strip()]):
            raise CliError(f"{what}: {item!r}: the number must be finite")
    return out


def add_out_option(p: argparse.ArgumentParser, help: str, default: str | None = None,
                   file: bool = False) -> None:
    """--out: a folder (a file with file=True) that can be written."""
    p.add_argument("--out", default=default, help=help,
                   type=(OutputFile if file else OutputDir)("--out"))


def add_json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the result as JSON")


# --- the step and the scenario ---------------------------------------------------------------

def add_step_options(p: argparse.ArgumentParser, window: bool = True) -> None:
    p.add_argument("--size", type=Quantity("--size"),
                   help=f"step size: {UNITS}, or with a unit (15deg, 0.26rad); z: a climb "
                        f"(default: the paper's)")
    if window:
        p.add_argument("--window", type=Number("--window", 0, lo_open=True, unit="s"),
                       help=f"s flown after the step, at most {MAX_FLIGHT_S:g} (default: the "
                            f"paper's, {WINDOWS})")


REFERENCE_UNITS = ("rad", "deg", "m")


def add_reference_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reference", metavar="CSV", type=InputFile("--reference"),
                   help="measured or reference trace of the step: overlaid and compared")
    p.add_argument("--reference-unit", choices=REFERENCE_UNITS,
                   help="the unit of the reference's values (default: the run log's, rad or m; "
                        "a trace that moves more than 5x the step is refused as a likely unit "
                        "mix-up)")


def add_dof_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dof", help=f"free degrees of freedom of the emulated rig, a subset of "
                                 f"{DOF_LETTERS} (default: the paper's rig for the axis)")


def step_size(axis: str, size: tuple[float, str | None] | None) -> float | None:
    """--size (a Quantity: the axis's display unit, or the unit typed with it) in SI; None: the
    paper's step. Its setpoint must fit the wire format."""
    if size is None:
        return None
    if axis == HOVER:
        raise CliError("--size: a hover has no step; give a step --axis")
    a = axes.get(axis)
    value, unit = size
    try:
        si = a.si(value, unit, "--size", value_of_column=False)
    except ValueError as e:
        raise CliError(str(e)) from None
    limit = sc.wire_limit(axis)
    if si == 0:
        raise CliError("--size must be a non-zero number, got 0")
    if abs(si) > limit:
        raise CliError(f"--size must be within +-{a.display(limit):g} {a.unit} for {axis} (the "
                       f"setpoint's wire range), got {value:g}{unit or ''}")
    return si


def check_window(window: float | None) -> float | None:
    """--window (> 0 s by its type) bounded: a run flies at most an hour."""
    if window is not None and window > MAX_FLIGHT_S:
        raise CliError(f"--window must be <= {MAX_FLIGHT_S:g} s (an hour of emulated flight), "
                       f"got {window:g}")
    return window


def build_scenario(axis: str, *, size: float | None = None, window: float | None = None,
                   schedule: str | None = None, name: str | None = None,
                   dof: str | None = None, seed: int = 0,
                   disturbances: sc.Disturbances | None = None,
                   bounded: bool = True) -> sc.Scenario:
    """A setpoint schedule from CSV, else a hover (`window` s) or the step on `axis`; bounded:
    at most MAX_FLIGHT_S (the live view instead flies until Ctrl-C)."""
    kw = {"disturbances": disturbances or sc.Disturbances(), "seed": seed}
    if dof:
        if not set(dof) <= set(DOF_LETTERS):
            raise CliError(f"--dof: letters from {DOF_LETTERS} only, got {dof!r}")
        kw["free_dof"] = dof
    window = check_window(window) if bounded else window
    size = step_size(axis, size)
    if schedule:
        s = sc.from_csv(schedule, **kw)
        if s.duration > MAX_FLIGHT_S:
            raise CliError(f"--schedule {schedule}: flies {s.duration:g} s; at most "
                           f"{MAX_FLIGHT_S:g} s (an hour of emulated flight)")
    elif axis == HOVER:
        s = sc.hover(window, **kw) if window else sc.hover(**kw)
    else:
        s = sc.step(axis, size=size, window=window, **kw)
    return s.with_(name=name) if name else s


# --- the emulated plant and its disturbances -------------------------------------------------

def add_elf_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--elf", type=Firmware("--elf"),
                   help="firmware ELF (default: the PlatformIO build output)")


def elf_path(args) -> Path:
    """--elf (checked as it was parsed), else the build output, which must exist."""
    return firmware_elf(args.elf)


def add_plant_options(p: argparse.ArgumentParser) -> None:
    add_elf_option(p)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="plant parameter for every run, e.g. kx=1.5 or mass=1.3 (repeatable)")
    p.add_argument("--seed", type=Number("--seed", 0, 2**64 - 1, integer=True), default=0,
                   help="seed of the disturbances and sensor noise (default 0)")
    g = p.add_argument_group(f"disturbances (all seeded by --seed; forces and moments within "
                             f"{FORCE_MAX:g} N, N m)")
    step_s = protocol.load().step_period_s
    g.add_argument("--wind", type=Vector("--wind", 3, FORCE_MAX, "N"), default="0,0,0",
                   help="constant wind force N, N frame: fx,fy,fz")
    g.add_argument("--gust", type=Number("--gust", 0, FORCE_MAX, unit="N"), default=0.0,
                   help="gust force std, N")
    g.add_argument("--lc-noise", type=Number("--lc-noise", 0, FORCE_MAX, unit="N or N m"),
                   default=0.0, help="load-cell noise std, N / N m")
    g.add_argument("--lc-bias", type=Vector("--lc-bias", 6, FORCE_MAX, "N or N m"),
                   default="0,0,0,0,0,0", help="load-cell bias fx,fy,fz,mx,my,mz")
    g.add_argument("--latency", type=Number("--latency", 0, 1, unit="s"), default=0.0,
                   help="telemetry latency, s, up to 1")
    g.add_argument("--jitter", type=Number("--jitter", 0, step_s, hi_open=True, unit="s"),
                   default=0.0, help="telemetry jitter, +- s, less than one HIL step "
                                     f"({step_s * 1e3:g} ms)")
    g.add_argument("--drop", type=Number("--drop", 0, 1, hi_open=True), default=0.0,
                   help="HIL frame drop probability")


def plant_params(args) -> dict[str, float]:
    """--param, checked against the plant's parameters and their physical ranges."""
    from quadhil.experiments.params import parse_param_overrides
    return parse_param_overrides(parse_assignments(args.param, "--param"))


def disturbances(args) -> sc.Disturbances:
    """The disturbance options (each checked by its type) as the runs take them."""
    return sc.Disturbances(wind=args.wind, gust_std=args.gust, loadcell_noise=args.lc_noise,
                           loadcell_bias=args.lc_bias, latency=args.latency, jitter=args.jitter,
                           drop=args.drop)


# --- the emulated board a run flies ----------------------------------------------------------

def add_board_image_options(p: argparse.ArgumentParser, eeprom: bool = True) -> None:
    """--eeprom / --gains / --factory: what the emulated board holds when the run starts."""
    g = p.add_argument_group("the emulated board (the run flies a copy; the image is unchanged)")
    if eeprom:
        add_eeprom_option(g, f"its EEPROM image (default {DEFAULT_EEPROM_HELP}; the image "
                             "`pid`/`config` --save write on the emu target)")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--gains", metavar="FILE", type=InputFile("--gains"),
                   help="fly this gain file's gains instead of the image's (as `pid save FILE` "
                        "writes)")
    x.add_argument("--factory", action="store_true",
                   help="fly the firmware's factory defaults (a blank EEPROM)")


def board_image(args) -> BoardImage:
    """The board image --eeprom / --gains / --factory choose; a bad gain file exits 2."""
    if args.factory:
        return image.factory()
    base = image.from_eeprom(emu_eeprom(args.eeprom))
    if not args.gains:
        if base.warning:
            print(base.warning, file=sys.stderr)
        return base
    try:
        return image.with_gain_file(base, args.gains, gain_file.read(args.gains))
    except gain_file.GainFileError as e:
        raise CliError(f"--gains {e}") from None


INPUT_OPTIONS = ("reference", "gains", "eeprom", "elf")


def refuse_own_inputs(args, outputs) -> None:
    """A command never writes over one of its inputs (`step --reference D/step-pitch.csv --out
    D` would replace the measurement with the run's own log)."""
    for name in INPUT_OPTIONS:
        given = getattr(args, name, None)
        for out in outputs if given else ():
            if _same_file(given, out):
                raise CliError(f"--{name} {given} is also what this command writes ({out}): "
                               "it would be overwritten; give another --out")


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:                 # one of them does not exist yet
        return Path(a).resolve() == Path(b).resolve()


# --- the target board ------------------------------------------------------------------------

BOARD_HELP = "a device path (/dev/ttyUSB0) or socket://host:port"


def add_target_options(p: argparse.ArgumentParser, emu: bool = True) -> None:
    """--target, its MSP --timeout and, where the target can be `emu`, its --eeprom."""
    g = p.add_argument_group("target")
    if emu:
        g.add_argument("--target", default="emu", type=Target("--target"),
                       help=f"the board: {BOARD_HELP}, loop://, or emu (default): the firmware "
                            "ELF under the emulator, its EEPROM in --eeprom")
        add_eeprom_option(g, f"emu target: EEPROM file (default {DEFAULT_EEPROM_HELP})")
    else:
        g.add_argument("--target", required=True, type=Target("--target"),
                       help=f"the board: {BOARD_HELP}; for an emulated board run `quadhil emu` "
                            "and give its pty (not `emu`: the loop needs a real-time board)")
    g.add_argument("--timeout", type=Number("--timeout", 0, 60, lo_open=True, unit="s"),
                   default=0.5, help="MSP reply timeout per request, s (default 0.5)")


def add_eeprom_option(p, help: str) -> None:
    p.add_argument("--eeprom", type=EepromImage("--eeprom"), help=help)


def emu_eeprom(path: str | Path | None) -> Path:
    """--eeprom (checked as it was parsed), else the default image, checked alike."""
    return Path(path) if path else Path(EepromImage("--eeprom")(str(default_eeprom_path())))


def open_target(spec: str, timeout: float, elf: str | Path | None = None,
                eeprom: str | Path | None = None) -> MspClient:
    """An MSP client for --target; `emu` runs `elf` (default: the build output) with `eeprom`.
    A target that cannot be opened exits 3 (MspError is mapped by the dispatcher)."""
    try:
        return open_board(spec, timeout=timeout, eeprom=emu_eeprom(eeprom),
                          elf=Path(elf) if elf else None)
    except OSError as e:
        raise CliError(f"cannot open target {spec}: {e}", EXIT_TARGET) from None


def check_confirmable(yes: bool, refusal: str) -> None:
    """Before anything happens: a question can be asked (a terminal) or --yes answered it;
    otherwise CliError(refusal)."""
    if not yes and not sys.stdin.isatty():
        raise CliError(refusal)


def confirm(question: str, refusal: str) -> None:
    """Ask on the terminal; anything but y/yes (or a closed terminal) raises CliError(refusal),
    exit EXIT_FAIL."""
    try:
        answer = input(question)
    except EOFError:                # the terminal closed: no answer is no
        answer = ""
    if answer.strip().lower() not in ("y", "yes"):
        raise CliError(refusal, EXIT_FAIL)


def open_client(args, elf: str | None = None) -> MspClient:
    """The client for add_target_options(emu=True)'s options."""
    return open_target(args.target, args.timeout, elf, args.eeprom)


# --- the live view ---------------------------------------------------------------------------

def add_view_options(p: argparse.ArgumentParser, switch: bool = True) -> None:
    """The live view's options, named alike on every command; `switch` adds --view to turn it
    on (without, the command always serves it)."""
    g = p.add_argument_group("live view")
    if switch:
        g.add_argument("--view", action="store_true", help="serve the live web view of the run")
    else:
        p.set_defaults(view=True)
    g.add_argument("--view-bind", default="127.0.0.1",
                   help="address to serve on (default loopback only; others need a token)")
    g.add_argument("--view-port", type=Number("--view-port", 0, 65535, integer=True), default=0,
                   help="port (default 0: a free one, printed)")
    g.add_argument("--view-token", help="secret every request must carry as ?token=...")
    g.add_argument("--view-rate", type=VIEW_RATE, default=30.0,
                   help="samples per second sent to the page, 20-60 (default 30)")
    g.add_argument("--no-browser", action="store_true", help="do not open a web browser")


def live_channel(args, **meta) -> LiveChannel | None:
    """The channel a run publishes to when the view is on; `meta` describes the run."""
    if not args.view:
        return None
    channel = LiveChannel()
    channel.meta = meta
    return channel


def attach_view(args, channel: LiveChannel | None):
    """Serve the view of `channel` as the options ask and print its URL; None without one."""
    if channel is None:
        return None
    from quadhil.view import ViewError, start_view
    try:
        view = start_view(channel, bind=args.view_bind, port=args.view_port,
                          token=args.view_token, open_browser=not args.no_browser,
                          rate_hz=args.view_rate)
    except ViewError as e:
        raise CliError(str(e)) from None
    print(f"live view: {view.url}", flush=True)
    return view
