"""`quadhil sweep`, `quadhil tune` and `quadhil report`: the experiments of the paper's Results
section (drag-coefficient sweeps, Tables 2-5), automatic gain tuning, and reports."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from quadhil import axes
from quadhil.board.gains import GAIN_KEYS, LOOPS, default_gains, read_gains, write_gains
from quadhil.board.msp import MspError
from quadhil.cli import options as opt, tune_limits
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError
from quadhil.cli.output import print_gains, say
from quadhil.cli.values import DaskAddress, InputFile, Number
from quadhil.experiments.cascade import STRATEGIES
from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.robust import VARIATIONS
from quadhil.vehicle.params import PARAM_AXIS

# The sweep, the tuner and the executors (numpy, scipy, the emulator) load in the commands.

# Tests point this at a model of the loop; None flies the firmware ELF under the emulator.
RUNNER = None

SWEEP_EPILOG = """\
examples:
  quadhil sweep kx=0.65,1,1.25,1.5,2,5 --axis x          the paper's Table 5 layout
  quadhil sweep cz=0.00006,0.003,0.0045,0.005,0.006,0.01  yaw (Table 2); the axis follows cz
  quadhil sweep kx+ky=1,1.25,1.5 --reference flight.csv   kx and ky tied, against a measurement
  quadhil sweep kz=0.1,0.3,0.5 --dask tcp://10.0.0.5:8786

Without --reference each run is compared with the run at the parameter's default value. A
reference is a CSV with a time column (t_s, t or time) and the axis's value in the run log's SI
units (rad; m, z down) - a measured trace or a previous run log."""

TUNE_EPILOG = """\
examples:
  quadhil tune --axis pitch                      tune the pitch loop, write it to the emulator
  quadhil tune --axis pitch --save               ... and persist it in the emulator's EEPROM
  quadhil tune --axis z --target /dev/ttyUSB0 --budget 60 --save
  quadhil tune --axis pitch --start kp=60,kd=30 --bounds kp=0.1:4
  quadhil tune --loops pitch,pos_x --axis x      pitch on the pitch step, then pos_x on the x step
  quadhil tune --axis pitch --robust -j 2        the worst case over the variation set
  quadhil tune --axis pitch --reference flight.csv --tune kp,kd   match a recorded step

Each cost evaluation is one closed-loop step run on the emulator (the paper's step for the axis);
the target's current gains (or --gains FILE's) are the start and the gains of the other loops.
The cost is the normalized ITAE (or RMSE) of the response against the ideal step, plus
overshoot-weight * O/100, plus the final error and the swing left in the last second (peak-to-
peak), each per step size; with --reference, the RMSE (rad or m) to the recorded trace after the
paper's preprocessing (each onset-aligned, windowed, resampled to 100 Hz) and nothing else.
--max-overshoot, --max-settling and --max-final-error constrain the --axis step: a candidate
that breaks one costs 1 more plus 10x its excess over the limit (as a share of it).
--min-phase-margin and --min-gain-margin: every candidate also flies a 40 s probe of each tuned
loop (`quadhil freq`'s measurement chirp, 0.5-31 Hz) and costs the same way below a margin; the
start and the tuned gains are then measured with the full 120 s chirp. When the tuned gains
still break a constraint, tune says NOT MET, writes nothing to the target and exits 1. Every
figure of the before/after table that got worse is named in a warning and in the result line.

The runs always fly the emulated board; the result is written to --target (default: the emulated
board, whose EEPROM --save persists). Writing to a real board asks on the terminal first, or
needs --yes (without a terminal, --yes or --no-write).

Several loops (--loops): in sequence (the default) inner loops first, each on its own axis's
step, then the outer ones on top of them, --axis being the last one's step; or all at once on
the --axis step (--strategy joint; always with --reference, one recorded step). --budget counts
candidate gain sets per stage; --size and --window are the --axis step's, the other stages fly
the paper's step of their axis.

--robust finds each loop's nominal optimum first, then from there minimizes the worst case over
these variations, on top of --param and the disturbance options, seeded alike for every
candidate (so the result is never worse in the worst case than the nominal optimum):
""" + "\n".join(f"  {v.name}: {v.about}" for v in VARIATIONS) + """

Results in OUT: tune.json (SI, units in the keys), history.csv, gains.json (every loop's tuned
gains, for --gains FILE), and the start and tuned runs of each scenario with their overlay plot.
A warning names any tuned gain that ended within 5 % of a bound, 5 % of its log2 search range."""


def add_experiment_options(p: argparse.ArgumentParser) -> None:
    """What sweep and tune share: the step, the plant and its disturbances, parallel runs."""
    opt.add_step_options(p)
    opt.add_plant_options(p)
    opt.add_json_option(p)
    g = p.add_argument_group("parallel runs")
    g.add_argument("--jobs", "-j", type=Number("--jobs", lo=1, integer=True), metavar="N",
                   help="local worker processes (default: all cores; 1 = serial, in-process)")
    g.add_argument("--dask", metavar="ADDRESS", type=DaskAddress("--dask"),
                   help="run on this Dask distributed scheduler, e.g. tcp://host:8786 "
                        "(workers need quadhil installed)")
    g.add_argument("--quiet", "-q", action="store_true", help="no progress output on stderr")


def add_reference_options(p: argparse.ArgumentParser, what: str, default_column: str,
                          checked: bool = True) -> None:
    """--reference and --ref-column, as sweep and tune take them; unchecked, the command reads
    the file itself and reports what is wrong with it (tune: before it reads the target)."""
    p.add_argument("--reference", metavar="CSV", help=what,
                   type=InputFile("--reference") if checked else None)
    p.add_argument("--ref-column", metavar="COL",
                   help=f"value column of --reference (default: {default_column})")


def register(sub) -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    s = sub.add_parser(
        "sweep", help="one closed-loop run per value of a plant parameter; paper-style table",
        description="Fly the axis's step once per value of a plant parameter and tabulate\n"
                    "RMSE, R, overshoot and median power frequency per value, like the paper's\n"
                    "Tables 2-5.", epilog=SWEEP_EPILOG, formatter_class=fmt)
    s.add_argument("spec", metavar="NAME=V1,V2,...",
                   help="plant parameter and its values (kx ky kz cx cy cz ixx iyy izz mass); "
                        "NAME+NAME=... ties several to each value")
    s.add_argument("--axis", choices=axes.NAMES,
                   help="step axis (default: the parameter's: kx->x, kz->z, cy->pitch, cz->yaw, "
                        "...)")
    add_reference_options(s, "measured trace or previous run log to compare with (default: the "
                             "run at the parameter's default value)",
                          "the axis's state column, else the first non-time column")
    opt.add_out_option(s, "output folder (default: runs/sweep-NAME)")
    s.add_argument("--no-plot", action="store_true", help="skip the overlay PNG")
    add_experiment_options(s)
    opt.add_board_image_options(s)
    s.set_defaults(func=cmd_sweep)

    t = sub.add_parser(
        "tune", help="automatic PID tuning in closed loop on the emulator; write to a target",
        description="Tune loops' gains with scipy.optimize, each evaluation a closed-loop step\n"
                    "run on the emulated board, then write the result to the target over MSP\n"
                    "(QH_SET_GAINS, verified with QH_GAINS) and, with --save, to its EEPROM.",
        epilog=TUNE_EPILOG, formatter_class=fmt)
    t.add_argument("--axis", required=True, choices=axes.NAMES, help="step axis to tune on")
    t.add_argument("--loop", help="loop to tune (default: the axis's: " +
                                  ", ".join(f"{n}->{a.loop}" for n, a in axes.AXES.items()) + ")")
    t.add_argument("--loops", metavar="LOOP,LOOP",
                   help="several loops, e.g. pitch,pos_x (inner loops are tuned first)")
    t.add_argument("--strategy", choices=STRATEGIES,
                   help="several loops: sequential (default: each on its own step, inner "
                        "first) or joint (all at once on the --axis step)")
    t.add_argument("--robust", action="store_true",
                   help="the nominal optimum, then the worst case over "
                        f"{len(VARIATIONS)} variations of plant and disturbances (below) from "
                        "there; each candidate flies all of them")
    add_reference_options(t, "a recorded step of --axis (time column and the axis's column in "
                             "SI, e.g. pitch_rad): find the gains whose run matches it",
                          "the axis's state column", checked=False)
    t.add_argument("--save", action="store_true", help="persist the result (EEPROM_WRITE)")
    t.add_argument("--yes", action="store_true",
                   help="write the result to a real --target without asking")
    tune_limits.add_options(t)
    t.add_argument("--no-write", action="store_true",
                   help="tune only: do not write the result to the target")
    t.add_argument("--budget", type=Number("--budget", lo=1, integer=True), default=40,
                   help="candidate gain sets per stage at most, each one run (--robust: a "
                        "nominal and a robust stage, one run per variation); default 40: 20-40 "
                        "s on 2 cores")
    t.add_argument("--method", choices=["nelder-mead", "de"], default="nelder-mead",
                   help="nelder-mead (default: best for small budgets) or de "
                        "(differential evolution: every generation in parallel)")
    t.add_argument("--objective", choices=["itae", "rmse"],
                   help="error measure against the ideal step (default itae)")
    t.add_argument("--overshoot-weight", type=Number("--overshoot-weight", 0, 1000),
                   help="cost added per 100 %% overshoot (default 1.0)")
    t.add_argument("--tune", dest="tune_keys", default="kp,ki,kd", metavar="K,K,...",
                   help="gains to tune, comma-separated (default kp,ki,kd)")
    t.add_argument("--start", metavar="K=V,...",
                   help="starting gains instead of the target's, e.g. kp=60,kd=30, or "
                        "pitch.kp=250,pos_x.kd=0.2 with several loops")
    t.add_argument("--bounds", action="append", default=[], metavar="GAIN=LO:HI",
                   help="search range as factors of the protocol.toml default (default kp "
                        "0.25:4, ki 0.125:4, kd 0.25:4), for every tuned loop, or "
                        "LOOP.GAIN=LO:HI for one; repeatable")
    opt.add_out_option(t, "output folder (default: runs/tune-LOOP)")
    t.add_argument("--keep-evals", action="store_true",
                   help="keep every evaluation's log in OUT/evals")
    opt.add_target_options(t)
    add_experiment_options(t)
    opt.add_board_image_options(t, eeprom=False)
    t.set_defaults(func=cmd_tune)

    r = sub.add_parser(
        "report", help="Markdown or HTML report of sweeps, tunings and runs",
        description="A report with the tables and plots of a set of runs: sweep folders\n"
                    "(sweep.json), tuning folders (tune.json), folders of run logs, or run log\n"
                    "CSVs; run parameters come from the JSON sidecars.",
        formatter_class=fmt)
    r.add_argument("inputs", nargs="+", metavar="RUN_DIR_OR_CSV")
    opt.add_out_option(r, "report file (default report.md; PNGs go to <name>_files/)",
                       default="report.md", file=True)
    r.add_argument("--html", action="store_true",
                   help="one self-contained HTML file (plots embedded)")
    r.add_argument("--title", help="report title")
    r.set_defaults(func=cmd_report)


def executor(args):
    from quadhil.experiments.executors import make_executor
    try:
        return make_executor(args.jobs, args.dask)
    except ExperimentError as e:
        code = EXIT_TARGET if args.dask and "connect" in str(e) else EXIT_USAGE
        raise CliError(str(e), code) from None


def run_inputs(args) -> dict:
    """The checked keyword arguments sweep and tune pass on alike."""
    if args.elf:
        opt.elf_path(args)
    return {"fixed": opt.plant_params(args), "disturbances": opt.disturbances(args),
            "size": opt.step_size(args.axis, args.size), "window": opt.check_window(args.window),
            "seed": args.seed, "elf": args.elf, "executor": lambda: executor(args),
            "runner": RUNNER, "out_dir": args.out, "progress": not args.quiet,
            "report": say(args.json)}


# --- sweep ---------------------------------------------------------------------------------------

def cmd_sweep(args) -> int:
    from quadhil.experiments.params import parse_sweep_spec
    from quadhil.experiments.sweep import run_sweep
    spec = parse_sweep_spec(args.spec)
    args.axis = args.axis or PARAM_AXIS[spec.names[0]]
    inputs = run_inputs(args)
    if args.ref_column and not args.reference:
        raise CliError("--ref-column needs --reference")
    res = run_sweep(spec, axis=args.axis, reference=args.reference, ref_column=args.ref_column,
                    plot=not args.no_plot, board=opt.board_image(args), **inputs)
    if args.json:
        print(json.dumps({"parameter": spec.label, "axis": res.axis,
                          "reference": res.reference_label, "note": res.reference_note,
                          "rows": [r.to_dict() for r in res.rows],
                          "best": res.best.trial if res.best else None,
                          "csv": str(res.csv_path), "markdown": str(res.markdown_path),
                          "plot": str(res.plot_path) if res.plot_path else None,
                          "failures": res.failures, "runs": res.runs,
                          "wall_s": round(res.wall_s, 3)},
                         indent=2, default=str))
    else:
        print(res.reference_note)
        print()
        print(res.table_text, end="")
        print()
        for f in res.failures:
            print(f"FAILED {f}")
        print(f"{res.runs} runs in {res.wall_s:.1f} s "
              f"({60.0 * res.runs / max(res.wall_s, 1e-9):.1f} runs/min)")
        print(f"table:   {res.markdown_path}, {res.csv_path}")
        if res.plot_path:
            print(f"plot:    {res.plot_path}")
        print(f"logs:    {res.out_dir}/")
    ok = [r for r in res.rows if r.comparison is not None]
    return 0 if ok and not res.failures else EXIT_FAIL


# --- tune ----------------------------------------------------------------------------------------

def gain_names(names: list[str], what: str) -> tuple[str, ...]:
    unknown = [k for k in names if k not in GAIN_KEYS]
    if unknown or not names:
        raise CliError(f"{what}: unknown gain(s) {', '.join(unknown) or '(none given)'}; "
                       f"choose from {', '.join(GAIN_KEYS)}")
    return tuple(names)


def parse_bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    bounds = {}
    for item in items:
        k, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            if not (sep and sep2):
                raise ValueError
            bounds[k.strip()] = (float(lo), float(hi))
        except ValueError:
            raise CliError(f"--bounds: expected GAIN=LOW:HIGH (factors of the default), got "
                           f"{item!r}") from None
    return bounds


def tune_loops(args) -> tuple[str, ...] | None:
    """--loop or --loops (None: the axis's loop); the loops are checked by check_inputs."""
    if args.loop and args.loops:
        raise CliError("--loop and --loops exclude each other")
    if args.loop and args.loop not in LOOPS:
        raise CliError(f"--loop: unknown loop {args.loop!r}; loops are {', '.join(LOOPS)}")
    if args.loops is not None:
        return tuple(x.strip() for x in args.loops.split(",") if x.strip())
    return (args.loop,) if args.loop else None


def start_gains(text: str | None) -> dict[str, float]:
    """--start K=V,... where K is a gain or LOOP.GAIN."""
    start = opt.parse_assignments([x for x in (text or "").split(",") if x.strip()], "--start")
    if start:
        gain_names([k.rpartition(".")[2] for k in start], "--start")
    return start


def cmd_tune(args) -> int:
    from quadhil.experiments.tune import check_inputs, tune_gains
    from quadhil.experiments.tune_limits import check_margins
    from quadhil.experiments.tune_report import summary_lines
    keys = gain_names([k.strip() for k in args.tune_keys.split(",") if k.strip()], "--tune")
    start = start_gains(args.start)
    bounds = parse_bounds(args.bounds)
    inputs = run_inputs(args)
    if args.save and args.no_write:
        raise CliError("--save and --no-write exclude each other")
    if args.ref_column and not args.reference:
        raise CliError("--ref-column needs --reference")
    loops = tune_loops(args)
    tune_kw = dict(loops=loops, strategy=args.strategy, start=start, keys=keys, bounds=bounds,
                   budget=args.budget, method=args.method, objective=args.objective,
                   overshoot_weight=args.overshoot_weight, robust=args.robust,
                   reference=args.reference, ref_column=args.ref_column,
                   constraints=tune_limits.constraints(args))
    # Every check that needs no board, before the target is asked or anything flies.
    loops = check_inputs(args.axis, **tune_kw)["loops"]
    margins = tune_limits.margins(args)
    check_margins(margins, loops, inputs["runner"])

    # The runs fly the board image; the start is its gains (a gain file's, the factory's, or
    # the target's). Reading the target first makes an unreachable one fail now, not after.
    board = opt.board_image(args)
    if board.kind == "file":
        base = board.gains
    elif board.kind == "factory" or (args.no_write and args.target != "emu"):
        base = default_gains()
    else:
        with opt.open_client(args, args.elf) as c:
            try:
                base = read_gains(c)
            except MspError as e:
                raise CliError(f"reading gains from {args.target}: {e}", EXIT_TARGET) from None
    confirm = None if args.no_write else tune_limits.write_confirmation(args)
    res = tune_gains(args.axis, base_gains=base, keep_evals=args.keep_evals, board=board,
                     margins=margins, **tune_kw, **inputs)

    written = saved = False
    if not args.no_write and not res.unmet:
        confirm(res.gain_file)
        with opt.open_client(args, args.elf) as c:
            try:
                for loop in loops:          # QH_SET_GAINS, then verified via QH_GAINS
                    write_gains(c, loop, res.best[loop])
                written = True
                if args.save:
                    c.request("EEPROM_WRITE")
                    saved = True
            except MspError as e:
                raise CliError(f"writing gains to {args.target}: {e}", EXIT_TARGET) from None
    if args.json:
        print(json.dumps({**res.to_dict(), "target": None if args.no_write else args.target,
                          "written": written, "saved": saved}, indent=2, default=str))
        return EXIT_FAIL if res.unmet else 0
    print("\n".join(summary_lines(res)))
    stages = f" over {len(res.stages)} stages" if len(res.stages) > 1 else ""
    print(f"{res.runs} closed-loop runs{stages} in {res.wall_s:.1f} s")
    print_gains({f"{lp} {which}": g[lp] for lp in loops
                 for which, g in (("was", res.start), ("now", res.best))})
    if written:
        print(f"written to {args.target} and verified" + ("; saved to EEPROM" if saved
                                                          else " (not saved: add --save)"))
    elif res.unmet and not args.no_write:
        print(f"not written to {args.target}: the tuned gains break the constraints")
    plots = "" if not res.plots else ", tune.png" if len(res.scenarios) == 1 else \
        f", SCENARIO/tune.png for {len(res.plots)} scenarios"
    print(f"results: {res.out_dir}/tune.json, history.csv{plots}")
    print(f"gains:   {res.gain_file} (fly them with --gains {res.gain_file})")
    return EXIT_FAIL if res.unmet else 0


# --- report --------------------------------------------------------------------------------------

def cmd_report(args) -> int:
    from quadhil.experiments.report import build_report
    out = Path(args.out)
    if args.html and out.suffix.lower() == ".md":
        out = out.with_suffix(".html")
    print(build_report(args.inputs, out, html_out=args.html or None, title=args.title))
    return 0
