"""`quadhil hil`: the real-time hardware-in-the-loop run at the HIL rate, a board (real, or
`quadhil emu` on a pty) closing the loop through a load cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quadhil import protocol
from quadhil.cli import options as opt
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, CliError
from quadhil.cli.output import progress_printer
from quadhil.cli.values import InputFile, LoadCell, Number
from quadhil.loop.realtime import HilError, RealtimeRun
from quadhil.vehicle import loadcell


def register(sub) -> None:
    h = sub.add_parser("hil", help="real-time HIL: a board (or `quadhil emu`) + a load cell")
    opt.add_target_options(h, emu=False)
    h.add_argument("--loadcell", required=True, type=LoadCell("--loadcell"),
                   help="udp://HOST:PORT or a serial URL (lines of 6 values), replay:FILE.csv, "
                        "or nidaq:Dev1/ai0:5")
    h.add_argument("--calibration", type=InputFile("--calibration"),
                   help="6x6 CSV matrix volts -> wrench (raw-volt sources)")
    h.add_argument("--tare-max-std", default=0.2,
                   type=Number("--tare-max-std", 0, opt.FORCE_MAX, lo_open=True, unit="N or N m"),
                   help="refuse to arm if the tare's std exceeds this (N, N m)")
    h.add_argument("--axis", default=opt.HOVER, choices=opt.RUN_AXES,
                   help="a hover (default) or the paper's step on this axis")
    opt.add_step_options(h)
    h.add_argument("--name", help="run name (default: from the scenario)")
    opt.add_dof_option(h)
    opt.add_out_option(h, "folder for the run log (default: runs)", default="runs")
    opt.add_view_options(h)
    h.set_defaults(func=cmd_hil)


def open_loadcell(spec: str, calibration: str | None):
    """udp://HOST:PORT or a serial URL: lines of six values; replay:FILE; nidaq:CHANNELS."""
    cal = None
    if calibration:
        try:
            cal = np.loadtxt(calibration, delimiter=",")
        except (OSError, ValueError) as e:
            raise CliError(f"--calibration {calibration}: {e}") from None
        if cal.shape != (6, 6):
            raise CliError(f"--calibration {calibration}: expected a 6x6 matrix (volts -> "
                           f"wrench), got shape {cal.shape}")
    units = "volts" if cal is not None else "wrench"
    if spec.startswith("replay:"):
        try:
            return loadcell.ReplaySource(spec.removeprefix("replay:"), units=units,
                                         calibration=cal)
        except (OSError, ValueError) as e:
            raise CliError(f"--loadcell {spec}: {e}") from None
    if spec.startswith("nidaq:"):
        if cal is None:
            raise CliError("nidaq: load cells need --calibration (6x6 volts -> wrench CSV)")
        try:
            return loadcell.NidaqSource(cal, channels=spec.removeprefix("nidaq:"))
        except (ImportError, ValueError) as e:
            raise CliError(f"--loadcell {spec}: {e}") from None
        except Exception as e:          # nidaqmx's DaqError: no such device or channel
            raise CliError(f"--loadcell {spec}: {e}", EXIT_TARGET) from None
    try:
        return loadcell.LineStreamSource(spec, units=units, calibration=cal)
    except (OSError, ValueError) as e:
        raise CliError(f"--loadcell {spec}: {e}", EXIT_TARGET) from None


def cmd_hil(args) -> int:
    if args.target == "emu":
        raise CliError("hil needs a board running in real time: start `quadhil emu --pty-link "
                       "PATH --loadcell-udp HOST:PORT` and give --target PATH --loadcell "
                       "udp://HOST:PORT")
    scenario = opt.build_scenario(args.axis, size=args.size, window=args.window,
                                  name=args.name, dof=args.dof)
    source = open_loadcell(args.loadcell, args.calibration)
    channel = opt.live_channel(args, scenario=scenario.name, target=args.target)
    view = None
    try:
        with opt.open_target(args.target, args.timeout) as client:
            run = RealtimeRun(client, source, scenario, Path(args.out) / f"hil-{scenario.name}.csv",
                              tare_max_std=args.tare_max_std,
                              progress=progress_printer(scenario.name), live=channel)
            view = opt.attach_view(args, channel)
            result = run.run()
    except (HilError, TimeoutError) as e:
        raise CliError(str(e), EXIT_FAIL) from None
    finally:
        source.close()
        if view:
            view.close()
    rate_hz = 1 / protocol.load().step_period_s
    print(f"log:      {result.log}\n"
          f"steps:    {result.steps} at {rate_hz:g} Hz, {result.overruns} overruns\n"
          f"jitter:   mean {result.jitter_us['mean']:.0f} us, p99 {result.jitter_us['p99']:.0f} us, "
          f"max {result.jitter_us['max']:.0f} us")
    return 0
