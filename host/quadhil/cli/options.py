"""The options several commands share, each declared once here, and the functions that turn what
was typed into what the runs take: the step (axis, size, window), the plant, the disturbances,
the target board, the live view, --out and --json. A bad value raises a CliError that names the
option, so it gets the same message and exit status on every command that has it."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from quadhil import axes, protocol
from quadhil import scenario as sc
from quadhil.board.client import MspClient
from quadhil.board.client import open_target as open_board
from quadhil.board import gain_file, image
from quadhil.board.image import DEFAULT_EEPROM, BoardImage, default_eeprom_path
from quadhil.cli.errors import EXIT_TARGET, CliError
from quadhil.experiments import parse_param_overrides
from quadhil.loop.live import LiveChannel
from quadhil.pio import firmware_elf_path
from quadhil.vehicle.plant import DOF_LETTERS

HOVER = "hover"
RUN_AXES = (*axes.NAMES, HOVER)         # what a run flies: a step on one axis, or a hover


def _per_axis(value) -> str:
    """'deg for roll/pitch/yaw, m for x/y/z': a property of the axis table, grouped."""
    groups: dict[str, list[str]] = {}
    for name, axis in axes.AXES.items():
        groups.setdefault(value(axis), []).append(name)
    return ", ".join(f"{v} for {'/'.join(names)}" for v, names in groups.items())


UNITS = _per_axis(lambda a: a.unit)
WINDOWS = _per_axis(lambda a: f"{a.window_s:g} s")


# --- values typed on the command line --------------------------------------------------------

def parse_vector(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise CliError(f"{what}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(v) != n:
        raise CliError(f"{what}: expected {n} comma-separated numbers, got {len(v)}")
    if not all(map(math.isfinite, v)):
        raise CliError(f"{what}: numbers must be finite, got {text!r}")
    return v


def parse_assignments(items: list[str], what: str) -> dict[str, float]:
    """NAME=NUMBER items -> dict, naming the bad item."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key.strip()] = float(value)
        except ValueError:
            raise CliError(f"{what}: expected NAME=NUMBER, got {item!r}") from None
    return out


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def add_out_option(p: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    p.add_argument("--out", default=default, help=help)


def add_json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the result as JSON")


# --- the step and the scenario ---------------------------------------------------------------

def add_step_options(p: argparse.ArgumentParser, window: bool = True) -> None:
    p.add_argument("--size", type=float, help=f"step size: {UNITS} (default: the paper's)")
    if window:
        p.add_argument("--window", type=float,
                       help=f"s flown after the step (default: the paper's, {WINDOWS})")


def add_dof_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dof", help=f"free degrees of freedom of the emulated rig, a subset of "
                                 f"{DOF_LETTERS} (default: the paper's rig for the axis)")


def step_size(axis: str, size: float | None) -> float | None:
    """--size, typed in the axis's display unit, in SI; None: the paper's step."""
    if size is None or axis == HOVER:
        return None
    if not math.isfinite(size) or size == 0:
        raise CliError(f"--size must be a non-zero number, got {size}")
    return axes.get(axis).from_display(size)


def check_window(window: float | None) -> float | None:
    if window is not None and not window > 0:
        raise CliError(f"--window must be > 0 s, got {window}")
    return window


def build_scenario(axis: str, *, size: float | None = None, window: float | None = None,
                   schedule: str | None = None, name: str | None = None,
                   dof: str | None = None, seed: int = 0,
                   disturbances: sc.Disturbances | None = None) -> sc.Scenario:
    """A setpoint schedule from CSV, else a hover (`window` s) or the step on `axis`."""
    kw = {"disturbances": disturbances or sc.Disturbances(), "seed": seed}
    if dof:
        if not set(dof) <= set(DOF_LETTERS):
            raise CliError(f"--dof: letters from {DOF_LETTERS} only, got {dof!r}")
        kw["free_dof"] = dof
    window = check_window(window)
    if schedule:
        s = sc.from_csv(schedule, **kw)
    elif axis == HOVER:
        s = sc.hover(window, **kw) if window else sc.hover(**kw)
    else:
        s = sc.step(axis, size=step_size(axis, size), window=window, **kw)
    return s.with_(name=name) if name else s


# --- the emulated plant and its disturbances -------------------------------------------------

def add_elf_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--elf", help="firmware ELF (default: the PlatformIO build output)")


def elf_path(args) -> Path:
    elf = Path(args.elf) if args.elf else firmware_elf_path()
    if not elf.exists():
        raise CliError(f"firmware ELF {elf} not found" + ("" if args.elf
                                                          else ": run `quadhil build`"))
    return elf


def add_plant_options(p: argparse.ArgumentParser) -> None:
    add_elf_option(p)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="plant parameter for every run, e.g. kx=1.5 or mass=1.3 (repeatable)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the disturbances and sensor noise (default 0)")
    g = p.add_argument_group("disturbances (all seeded by --seed)")
    g.add_argument("--wind", default="0,0,0", help="constant wind force N, N frame: fx,fy,fz")
    g.add_argument("--gust", type=float, default=0.0, help="gust force std, N")
    g.add_argument("--lc-noise", type=float, default=0.0, help="load-cell noise std, N / N m")
    g.add_argument("--lc-bias", default="0,0,0,0,0,0", help="load-cell bias fx,fy,fz,mx,my,mz")
    g.add_argument("--latency", type=float, default=0.0, help="telemetry latency, s")
    g.add_argument("--jitter", type=float, default=0.0,
                   help="telemetry jitter, +- s, less than one HIL step "
                        f"({protocol.load().step_period_s * 1e3:g} ms)")
    g.add_argument("--drop", type=float, default=0.0, help="HIL frame drop probability")


def plant_params(args) -> dict[str, float]:
    """--param, checked against the plant's parameters and their physical ranges."""
    return parse_param_overrides(parse_assignments(args.param, "--param"))


def disturbances(args) -> sc.Disturbances:
    """The one check of the disturbance options (NaN fails every comparison, so is refused)."""
    for option, value in (("--gust", args.gust), ("--lc-noise", args.lc_noise),
                          ("--latency", args.latency)):
        if not value >= 0:
            raise CliError(f"{option} must be >= 0, got {value}")
    step_s = protocol.load().step_period_s
    if not 0 <= args.jitter < step_s:
        raise CliError(f"--jitter must be in [0, {step_s:g}) s, one HIL step, got {args.jitter}")
    if not 0 <= args.drop < 1:
        raise CliError(f"--drop must be in [0, 1), got {args.drop}")
    return sc.Disturbances(wind=parse_vector(args.wind, 3, "--wind"), gust_std=args.gust,
                           loadcell_noise=args.lc_noise,
                           loadcell_bias=parse_vector(args.lc_bias, 6, "--lc-bias"),
                           latency=args.latency, jitter=args.jitter, drop=args.drop)


# --- the emulated board a run flies ----------------------------------------------------------

def add_board_image_options(p: argparse.ArgumentParser, eeprom: bool = True) -> None:
    """--eeprom / --gains / --factory: what the emulated board holds when the run starts."""
    g = p.add_argument_group("the emulated board (the run flies a copy; the image is unchanged)")
    if eeprom:
        g.add_argument("--eeprom", help=f"its EEPROM image (default {DEFAULT_EEPROM}, the "
                                        "image `pid`/`config` --save write on the emu target)")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--gains", metavar="FILE", help="fly this gain file's gains instead of the "
                                                   "image's (as `pid save FILE` writes)")
    x.add_argument("--factory", action="store_true",
                   help="fly the firmware's factory defaults (a blank EEPROM)")


def board_image(args) -> BoardImage:
    """The board image --eeprom / --gains / --factory choose; a bad gain file exits 2."""
    if args.factory:
        return image.factory()
    base = image.from_eeprom(emu_eeprom(args.eeprom))
    if not args.gains:
        return base
    try:
        return image.with_gain_file(base, args.gains, gain_file.read(args.gains))
    except gain_file.GainFileError as e:
        raise CliError(f"--gains {e}") from None


# --- the target board ------------------------------------------------------------------------

BOARD_HELP = "a device path (/dev/ttyUSB0) or socket://host:port"


def add_target_options(p: argparse.ArgumentParser, emu: bool = True) -> None:
    """--target, its MSP --timeout and, where the target can be `emu`, its --eeprom."""
    g = p.add_argument_group("target")
    if emu:
        g.add_argument("--target", default="emu",
                       help=f"the board: {BOARD_HELP}, loop://, or emu (default): the firmware "
                            "ELF under the emulator, its EEPROM in --eeprom")
        g.add_argument("--eeprom", help="emu target: EEPROM file (default "
                                        f"{DEFAULT_EEPROM})")
    else:
        g.add_argument("--target", required=True,
                       help=f"the board: {BOARD_HELP}; for an emulated board run `quadhil emu` "
                            "and give its pty (not `emu`: the loop needs a real-time board)")
    g.add_argument("--timeout", type=float, default=0.5,
                   help="MSP reply timeout per request, s (default 0.5)")


def emu_eeprom(path: str | Path | None) -> Path:
    return Path(path) if path else default_eeprom_path()


def open_target(spec: str, timeout: float, elf: str | Path | None = None,
                eeprom: str | Path | None = None) -> MspClient:
    """An MSP client for --target; `emu` runs `elf` (default: the build output) with `eeprom`.
    A target that cannot be opened exits 3 (MspError is mapped by the dispatcher)."""
    if not timeout > 0:
        raise CliError(f"--timeout must be > 0 s, got {timeout}")
    try:
        return open_board(spec, timeout=timeout, eeprom=emu_eeprom(eeprom),
                          elf=Path(elf) if elf else None)
    except OSError as e:
        raise CliError(f"cannot open target {spec}: {e}", EXIT_TARGET) from None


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
    g.add_argument("--view-port", type=int, default=0,
                   help="port (default 0: a free one, printed)")
    g.add_argument("--view-token", help="secret every request must carry as ?token=...")
    g.add_argument("--view-rate", type=float, default=30.0,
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
