"""`quadhil hil`: the real-time hardware-in-the-loop run at the HIL rate, a board (real, or
`quadhil emu` on a pty) closing the loop through a load cell."""

from __future__ import annotations

from pathlib import Path

from quadhil import protocol
from quadhil.cli import options as opt
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, CliError
from quadhil.cli.output import progress_printer
from quadhil.cli.run import finish, load_reference, step_metrics
from quadhil.cli.values import InputFile, LoadCell, Number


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
    h.add_argument("--duration", type=Number("--duration", 0, opt.MAX_FLIGHT_S, lo_open=True,
                                              unit="s"),
                   help="s flown after arming, the step's lead included (default: a 10 s hover, "
                        "or the step's lead and window); instead of --window")
    opt.add_reference_option(h)
    h.add_argument("--yes", action="store_true",
                   help="arm without asking (scripts); otherwise a terminal must confirm")
    h.add_argument("--name", help="run name (default: from the scenario)")
    opt.add_dof_option(h)
    opt.add_out_option(h, "folder for the run log and plot (default: runs)", default="runs")
    h.add_argument("--no-plot", action="store_true", help="skip the PNG")
    opt.add_json_option(h)
    opt.add_view_options(h)
    h.set_defaults(func=cmd_hil)


def open_loadcell(spec: str, calibration: str | None):
    """udp://HOST:PORT or a serial URL: lines of six values; replay:FILE; nidaq:CHANNELS."""
    import numpy as np
    from quadhil.vehicle import loadcell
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


def loadcell_record(args) -> dict:
    """The load cell as the run's record names it: its spec and, when given, the calibration
    file's path and digest."""
    from quadhil.board.image import sha256
    out: dict = {"spec": args.loadcell}
    if args.calibration:
        out["calibration"] = {"path": str(args.calibration),
                              "sha256": sha256(Path(args.calibration).read_bytes())}
    return out


def scenario_of(args):
    """The run's scenario: --duration sets how long it flies after arming."""
    if args.duration is not None and args.window is not None:
        raise CliError("--duration and --window both set the run's length: give one")
    hover = args.axis == opt.HOVER and args.duration is not None
    window = args.duration if hover else args.window
    scenario = opt.build_scenario(args.axis, size=args.size, window=window, name=args.name,
                                  dof=args.dof)
    if args.duration is not None and scenario.step_axis:
        lead = scenario.schedule[1][0]
        if args.duration <= lead:
            raise CliError(f"--duration must exceed the step's {lead:g} s lead, got "
                           f"{args.duration:g}")
        scenario = scenario.with_(duration=args.duration)
    return scenario


def confirmation(args):
    """Asked once the load cell is tared, right before the motors arm: on a terminal, unless
    --yes; without a terminal only --yes arms."""
    def confirm(target: str) -> None:
        if args.yes:
            return
        opt.check_confirmable(False, "hil arms the motors: confirm on a terminal, or pass --yes")
        opt.confirm(f"arm the motors on {target}? props off or vehicle clamped, load cell tared "
                    "[y/N] ", "not armed: the run was not confirmed")
    return confirm


def summarize(result, scenario) -> dict:
    return {"log": str(result.log), "steps": result.steps,
            "rate_hz": 1 / protocol.load().step_period_s, "overruns": result.overruns,
            "jitter_us": {k: round(v) for k, v in result.jitter_us.items()}} \
        | step_metrics(result.log, scenario)


def cmd_hil(args) -> int:
    from quadhil.loop.realtime import HilError, RealtimeRun
    if args.target == "emu":
        raise CliError("hil needs a board running in real time: start `quadhil emu --pty-link "
                       "PATH --loadcell-udp HOST:PORT` and give --target PATH --loadcell "
                       "udp://HOST:PORT")
    scenario = scenario_of(args)
    reference = load_reference(args, scenario)
    source = open_loadcell(args.loadcell, args.calibration)
    channel = opt.live_channel(args, scenario=scenario.name, target=args.target)
    view = None
    try:
        with opt.open_target(args.target, args.timeout) as client:
            run = RealtimeRun(client, source, scenario, Path(args.out) / f"hil-{scenario.name}.csv",
                              tare_max_std=args.tare_max_std, confirm=confirmation(args),
                              progress=progress_printer(scenario.name), live=channel,
                              record={"loadcell": loadcell_record(args)})
            view = opt.attach_view(args, channel)
            result = run.run()
    except (HilError, TimeoutError) as e:
        raise CliError(str(e), EXIT_FAIL) from None
    finally:
        source.close()
        if view:
            view.close()
    finish(args, summarize(result, scenario), result.log, scenario, reference)
    return 0
