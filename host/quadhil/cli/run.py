"""`quadhil sim` and `quadhil step`: the emulated closed loop in lockstep, one run or the same run
in each of several state sources compared with the first."""

from __future__ import annotations

import json
from pathlib import Path

from quadhil import axes, protocol
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import comparison_lines, format_summary, progress_printer
from quadhil.cli.values import InputFile, RunName, Vector

SOURCES = protocol.load().enum("source")
SOURCE_NAMES = {v: k for k, v in SOURCES.items()}
PAPER_STEPS = ", ".join(f"{n} {a.display(a.step_size):g} {a.unit}" for n, a in axes.AXES.items())


def register(sub) -> None:
    s = sub.add_parser("sim", help="emulated closed loop (lockstep): a step response by default")
    s.add_argument("--axis", default="pitch", choices=opt.RUN_AXES,
                   help="the paper's step on this axis (default pitch), or a hover")
    s.add_argument("--schedule", metavar="CSV", type=InputFile("--schedule"),
                   help="fly a setpoint schedule instead of a step: rows t_s,mode,x_m,y_m,z_m,"
                        "roll_deg,pitch_deg,yaw_deg")
    add_lockstep_options(s)
    s.set_defaults(func=cmd_sim)

    st = sub.add_parser("step", help=f"the paper's step response on one axis ({PAPER_STEPS}), "
                                     "plotted against a reference trace if given; takes sim's "
                                     "options")
    st.add_argument("axis", choices=axes.NAMES)
    add_lockstep_options(st)
    st.set_defaults(func=cmd_sim, schedule=None)


def add_lockstep_options(p) -> None:
    opt.add_step_options(p)
    opt.add_reference_option(p)
    p.add_argument("--source", help="state source set on the board before arming: "
                                    f"{', '.join(SOURCES)} (default: the board's config); a "
                                    "comma list, e.g. hil,mocap, flies the run in each and "
                                    "compares them with the first")
    p.add_argument("--imu-noise", metavar="GYRO,ACC",
                   type=Vector("--imu-noise", 2, 1000, "rad/s, m/s^2"),
                   help="emulated MPU-6050 white noise std, rad/s and m/s^2 (seeded by --seed); "
                        "attaches the IMU with any source")
    p.add_argument("--speed", type=opt.SPEED,
                   help="pace at this x real time, up to 1000 (default: as fast as possible; 1 "
                        "with --view)")
    p.add_argument("--name", type=RunName("--name"), help="run name (default: from the scenario)")
    opt.add_dof_option(p)
    opt.add_plant_options(p)
    opt.add_board_image_options(p)
    opt.add_out_option(p, "folder for logs and plots (default: runs)", default="runs")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    opt.add_json_option(p)
    opt.add_view_options(p)


def parse_sources(text: str | None) -> list[str | None]:
    if not text:
        return [None]
    sources = [x.strip() for x in text.split(",")]
    if any(x not in SOURCES for x in sources) or len(set(sources)) != len(sources):
        raise CliError(f"--source: distinct names from {', '.join(SOURCES)}, got {text!r}")
    return sources


def check_imu_noise(noise: tuple[float, float] | None) -> tuple[float, float] | None:
    if noise and min(noise) < 0:
        raise CliError("--imu-noise: standard deviations must be >= 0")
    return noise


def flight(args):
    """fly(scenario, source) -> RunResult with the run options, all checked before any run."""
    from quadhil.loop.lockstep import LockstepRun
    from quadhil.vehicle.sensors import ImuModel
    elf = opt.elf_path(args)
    params = opt.plant_params(args)
    noise = check_imu_noise(args.imu_noise)
    board = opt.board_image(args)

    def fly(scenario, source: str | None):
        log = Path(args.out) / f"{scenario.name}.csv"
        opt.refuse_own_inputs(args, [log, log.with_suffix(".json"), log.with_suffix(".png")])
        channel = opt.live_channel(args, scenario=scenario.name)
        # Served first: a view option it refuses leaves no run behind.
        view = opt.attach_view(args, channel)
        try:
            # Each run gets a fresh IMU: its noise generator starts from --seed every time.
            imu = ImuModel(noise_gyro=noise[0], noise_acc=noise[1],
                           seed=args.seed) if noise else None
            return LockstepRun(elf, scenario, log,
                               plant_params=params, progress=progress_printer(scenario.name),
                               live=channel, pace=args.speed or (1.0 if channel else None),
                               source=source, imu=imu, board=board).run()
        finally:
            if view:
                view.close()
    return fly


def summarize(result, scenario) -> dict:
    summary = {"log": str(result.log), "sim_s": round(result.sim_s, 3),
               "wall_s": round(result.wall_s, 3),
               "realtime_factor": round(result.realtime_factor, 2),
               "wall_share": {k: round(v / result.wall_s, 3) for k, v in result.breakdown.items()},
               "uart0": result.emulator["uart"][0]}
    if "source" in result.telemetry:
        summary["source"] = SOURCE_NAMES.get(result.telemetry["source"],
                                             result.telemetry["source"])
    return summary | step_metrics(result.log, scenario)


def step_metrics(log, scenario) -> dict:
    """A step run's record (analysis.metrics.step_metrics: SI, the unit in each key) with its
    axis, the unit and the target; {} for a run without a step."""
    if not scenario.step_axis:
        return {}
    from quadhil.analysis import metrics
    axis = axes.get(scenario.step_axis)
    _, _, sp = metrics.step_traces(log, axis.name)
    return dict(axis=axis.name, unit=metrics.si_unit(axis.name), target=float(sp[-1]),
                **metrics.step_metrics(log, axis.name))


def load_reference(args, scenario):
    """--reference's trace, checked before any run; None without one."""
    if not args.reference:
        return None
    if not scenario.step_axis:
        raise CliError("--reference compares step responses: give a step axis")
    import numpy as np

    from quadhil.analysis import metrics, traces
    axis = axes.get(scenario.step_axis)
    if args.reference_unit and (args.reference_unit == "m") == axis.is_angle:
        raise CliError(f"--reference-unit {args.reference_unit}: {axis.name} is "
                       f"{'an angle (rad, deg)' if axis.is_angle else 'a position (m)'}")
    t, y = metrics.load_trace(args.reference, axis=scenario.step_axis)
    if args.reference_unit == "deg":
        y = np.radians(y)
    try:
        traces.check_scale(args.reference, y, scenario.step_axis, scenario.step_size,
                           named_unit=args.reference_unit is not None)
    except ValueError as e:
        raise CliError(f"--reference {e}") from None
    return t, y


def finish(args, summary: dict, log: Path, scenario, reference) -> None:
    """A run's comparison with --reference and its plot added to `summary`, then printed."""
    if reference is not None:
        from quadhil.analysis import metrics
        run = metrics.load_trace(log, axis=scenario.step_axis)
        summary["vs_reference"] = metrics.compare(run, reference, scenario.step_axis,
                                                  target=summary["target"]).to_row()
    if scenario.step_axis and not args.no_plot:
        from quadhil.analysis.plot import step_plot
        png = step_plot(log, scenario.step_axis, log.with_suffix(".png"),
                        reference=args.reference)
        summary["plot"] = str(png)
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))


def cmd_sim(args) -> int:
    scenario = opt.build_scenario(args.axis, size=args.size, window=args.window,
                                  schedule=args.schedule, name=args.name, dof=args.dof,
                                  seed=args.seed, disturbances=opt.disturbances(args))
    sources = parse_sources(args.source)
    fly = flight(args)
    if len(sources) > 1:
        return compare_sources(args, fly, scenario, sources)
    reference = load_reference(args, scenario)
    result = fly(scenario, sources[0])
    finish(args, summarize(result, scenario), result.log, scenario, reference)
    return 0


def compare_sources(args, fly, scenario, sources: list[str]) -> int:
    """The same scenario flown in each state source; the first is the reference (trace B of
    metrics.compare), every other is compared with it: RMSE and Pearson R, overlay plot."""
    if args.view:
        raise CliError("--view flies one run: give a single --source")
    if args.reference:
        raise CliError("--reference compares one run: with several sources the first is the "
                       "reference")
    if not scenario.step_axis:
        raise CliError("--source with several sources compares step responses: give an axis")
    from quadhil.analysis import metrics
    runs = {}
    for src in sources:
        sc = scenario.with_(name=f"{scenario.name}-{src}")
        runs[src] = summarize(fly(sc, src), sc)
    ref = sources[0]
    ref_trace = metrics.load_trace(runs[ref]["log"], axis=scenario.step_axis)
    comparison = {}
    for src in sources[1:]:
        trace = metrics.load_trace(runs[src]["log"], axis=scenario.step_axis)
        # One schedule: each run's onset is searched from the step command on, so an onboard
        # hold's wander before it does not count as the step's motion
        c = metrics.compare(trace, ref_trace, scenario.step_axis, target=runs[ref]["target"],
                            commanded_at=scenario.step_time)
        comparison[f"{src}_vs_{ref}"] = c.to_row()
    summary = {"axis": scenario.step_axis, "sources": sources, "runs": runs,
               "comparison": comparison}
    if not args.no_plot:
        from quadhil.analysis.plot import overlay_plot
        png = Path(args.out) / f"{scenario.name}-{'-'.join(sources)}.png"
        summary["plot"] = str(overlay_plot([(s, runs[s]["log"]) for s in sources],
                                           scenario.step_axis, png,
                                           title=f"{scenario.step_axis} step: "
                                                 f"{' vs '.join(sources)}"))
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    lines = []
    for src in sources:
        lines += [f"== source {src}", format_summary(runs[src])]
    for name, row in comparison.items():
        lines += [f"== {name}", *comparison_lines(row)]
    if "plot" in summary:
        lines.append(f"overlay plot:   {summary['plot']}")
    print("\n".join(lines))
    return 0
