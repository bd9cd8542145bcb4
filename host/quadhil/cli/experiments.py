"""`quadhil sweep`, `quadhil tune` and `quadhil report`: the experiments of the paper's Results
section (drag-coefficient sweeps, Tables 2-5), automatic gain tuning, and reports.

cli.py plugs these in with register(subparsers) and COMMANDS; `python -m quadhil.cli_experiments`
runs them on their own."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError, parse_assignments

AXES = ["roll", "pitch", "yaw", "x", "y", "z"]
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

Each cost evaluation is one closed-loop step run on the emulator (the paper's step for the axis);
the target's current gains are the start and the gains of the other loops. The cost is the
normalized ITAE (or RMSE) of the response against the ideal step, plus overshoot-weight * O/100."""


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def add_exec_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("parallel runs")
    g.add_argument("--jobs", "-j", type=positive_int, metavar="N",
                   help="local worker processes (default: all cores; 1 = serial, in-process)")
    g.add_argument("--dask", metavar="ADDRESS",
                   help="run on this Dask distributed scheduler, e.g. tcp://host:8786 "
                        "(workers need quadhil installed)")
    g.add_argument("--quiet", "-q", action="store_true", help="no progress output on stderr")


def add_common_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--elf", help="firmware ELF (default: the PlatformIO build output)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="fixed plant parameter for every run, e.g. cy=0.165 (repeatable)")
    p.add_argument("--size", type=float,
                   help="step size: deg for roll/pitch/yaw, m for x/y/z (default: the paper's)")
    p.add_argument("--window", type=float,
                   help="s after the step to judge (default: the paper's, 5 s pitch/yaw, "
                        "10 s x/y, 14 s z)")
    p.add_argument("--seed", type=int, default=0, help="scenario seed (default 0)")
    g = p.add_argument_group("disturbances (all seeded, the same in every run)")
    g.add_argument("--wind", default="0,0,0", help="constant wind force N, N frame: fx,fy,fz")
    g.add_argument("--gust", type=float, default=0.0, help="gust force std, N")
    g.add_argument("--lc-noise", type=float, default=0.0, help="load-cell noise std, N / N m")
    g.add_argument("--latency", type=float, default=0.0, help="telemetry latency, s")
    g.add_argument("--jitter", type=float, default=0.0, help="telemetry jitter, +- s")
    g.add_argument("--drop", type=float, default=0.0, help="HIL frame drop probability")


def register(subparsers) -> None:
    """Add `sweep`, `tune` and `report` to quadhil's subparsers."""
    fmt = argparse.RawDescriptionHelpFormatter
    s = subparsers.add_parser(
        "sweep", help="one closed-loop run per value of a plant parameter; paper-style table",
        description="Fly the axis's step once per value of a plant parameter and tabulate\n"
                    "RMSE, R, overshoot and median power frequency per value, like the paper's\n"
                    "Tables 2-5.", epilog=SWEEP_EPILOG, formatter_class=fmt)
    s.add_argument("spec", metavar="NAME=V1,V2,...",
                   help="plant parameter and its values (kx ky kz cx cy cz ixx iyy izz mass); "
                        "NAME+NAME=... ties several to each value")
    s.add_argument("--axis", choices=AXES,
                   help="step axis (default: the parameter's: kx->x, kz->z, cy->pitch, cz->yaw, "
                        "...)")
    s.add_argument("--reference", metavar="CSV",
                   help="measured trace or previous run log to compare with (default: the run "
                        "at the parameter's default value)")
    s.add_argument("--ref-column", metavar="COL",
                   help="value column of --reference (default: the axis's state column, else "
                        "the first non-time column)")
    s.add_argument("--out", help="output folder (default: runs/sweep-NAME)")
    s.add_argument("--no-plot", action="store_true", help="skip the overlay PNG")
    s.add_argument("--json", action="store_true", help="print the result as JSON")
    add_common_run_options(s)
    add_exec_options(s)

    t = subparsers.add_parser(
        "tune", help="automatic PID tuning in closed loop on the emulator; write to a target",
        description="Tune one loop's gains with scipy.optimize, each evaluation a closed-loop\n"
                    "step run on the emulated board, then write the result to the target over\n"
                    "MSP (QH_SET_GAINS, verified with QH_GAINS) and, with --save, to its EEPROM.",
        epilog=TUNE_EPILOG, formatter_class=fmt)
    t.add_argument("--axis", required=True, choices=AXES, help="step axis to tune on")
    t.add_argument("--loop", help="loop to tune (default: the axis's: pitch->pitch, z->alt, "
                                  "x->pos_x, ...)")
    t.add_argument("--target", default="emu",
                   help="where the result goes: emu (default), /dev/ttyUSB0, socket://host:port")
    t.add_argument("--save", action="store_true", help="persist the result (EEPROM_WRITE)")
    t.add_argument("--no-write", action="store_true",
                   help="tune only: do not write the result to the target")
    t.add_argument("--budget", type=positive_int, default=40,
                   help="closed-loop runs at most (default 40: 20-40 s on 2 cores)")
    t.add_argument("--method", choices=["nelder-mead", "de"], default="nelder-mead",
                   help="nelder-mead (default: best for small budgets) or de "
                        "(differential evolution: every generation in parallel)")
    t.add_argument("--objective", choices=["itae", "rmse"], default="itae",
                   help="error measure against the ideal step (default itae)")
    t.add_argument("--overshoot-weight", type=float, default=1.0,
                   help="cost added per 100 %% overshoot (default 1.0)")
    t.add_argument("--gains", default="kp,ki,kd",
                   help="gains to tune, comma-separated (default kp,ki,kd)")
    t.add_argument("--start", metavar="K=V,...",
                   help="starting gains instead of the target's, e.g. kp=60,kd=30")
    t.add_argument("--bounds", action="append", default=[], metavar="GAIN=LO:HI",
                   help="search range as factors of the protocol.toml default (default kp "
                        "0.25:4, ki 0.125:4, kd 0.25:4); repeatable")
    t.add_argument("--out", help="output folder (default: runs/tune-LOOP)")
    t.add_argument("--keep-evals", action="store_true",
                   help="keep every evaluation's log in OUT/evals")
    t.add_argument("--timeout", type=float, default=0.5, help="MSP reply timeout, s")
    t.add_argument("--eeprom", help=argparse.SUPPRESS)       # emu target's EEPROM file (tests)
    t.add_argument("--json", action="store_true", help="print the result as JSON")
    add_common_run_options(t)
    add_exec_options(t)

    r = subparsers.add_parser(
        "report", help="Markdown or HTML report of sweeps, tunings and runs",
        description="A report with the tables and plots of a set of runs: sweep folders\n"
                    "(sweep.json), tuning folders (tune.json), folders of run logs, or run log\n"
                    "CSVs; run parameters come from the JSON sidecars.",
        formatter_class=fmt)
    r.add_argument("inputs", nargs="+", metavar="RUN_DIR_OR_CSV")
    r.add_argument("-o", "--output", default="report.md",
                   help="report file (default report.md; PNGs go to <name>_files/)")
    r.add_argument("--html", action="store_true",
                   help="one self-contained HTML file (plots embedded)")
    r.add_argument("--title", help="report title")


# --- helpers -------------------------------------------------------------------------------------

def _executor(args):
    from quadhil.experiments import ExperimentError, make_executor
    try:
        return make_executor(args.jobs, args.dask)
    except ExperimentError as e:
        code = EXIT_TARGET if args.dask and "connect" in str(e) else EXIT_USAGE
        raise CliError(str(e), code) from None


def _size(args):
    if args.size is None:
        return None
    if not math.isfinite(args.size) or args.size == 0:
        raise CliError(f"--size must be a non-zero number, got {args.size}")
    return math.radians(args.size) if args.axis in ("roll", "pitch", "yaw") else args.size


def _fixed(args) -> dict:
    from quadhil.experiments import ExperimentError, parse_param_overrides
    try:
        return parse_param_overrides(parse_assignments(args.param, "--param"))
    except ExperimentError as e:
        raise CliError(str(e)) from None


def _disturbances(args):
    from quadhil.cli import parse_vector
    from quadhil.scenario import Disturbances
    if not 0.0 <= args.drop < 1.0:
        raise CliError("--drop must be in [0, 1)")
    if args.latency < 0 or not 0 <= args.jitter < 0.008:
        raise CliError("--latency must be >= 0 and --jitter in [0, 0.008) s")
    if args.gust < 0 or args.lc_noise < 0:
        raise CliError("--gust and --lc-noise must be >= 0")
    return Disturbances(wind=parse_vector(args.wind, 3, "--wind"), gust_std=args.gust,
                        loadcell_noise=args.lc_noise, latency=args.latency, jitter=args.jitter,
                        drop=args.drop)


def _csv_assignments(text: str | None, what: str) -> dict[str, float]:
    if not text:
        return {}
    return parse_assignments([x for x in text.split(",") if x.strip()], what)


# --- sweep ---------------------------------------------------------------------------------------

def cmd_sweep(args) -> int:
    from quadhil import experiments as ex
    try:
        spec = ex.parse_sweep_spec(args.spec)
    except ex.ExperimentError as e:
        raise CliError(str(e)) from None
    args.axis = args.axis or ex.PARAM_AXIS[spec.names[0]]
    fixed = _fixed(args)
    dist = _disturbances(args)
    size = _size(args)
    if args.window is not None and not args.window > 0:
        raise CliError(f"--window must be > 0 s, got {args.window}")
    if args.ref_column and not args.reference:
        raise CliError("--ref-column needs --reference")
    say = (lambda line: None) if args.json else (lambda line: print(line, flush=True))
    try:
        res = ex.run_sweep(spec, axis=args.axis, out_dir=args.out, reference=args.reference,
                           ref_column=args.ref_column, fixed=fixed, size=size,
                           window=args.window, seed=args.seed, elf=args.elf,
                           executor=lambda: _executor(args), runner=RUNNER,
                           progress=not args.quiet, plot=not args.no_plot, report=say,
                           disturbances=dist)
    except ex.ExperimentError as e:
        raise CliError(str(e)) from None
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

def open_target(spec: str, timeout: float, elf=None, eeprom=None):
    """An MSP client for --target; `emu` honours --elf and --eeprom."""
    from quadhil.board import msp
    from quadhil.board.transport import DEFAULT_EMU_EEPROM, EmulatorTransport
    from quadhil.board.transport import open_target as _open
    try:
        if spec == "emu" and (elf or eeprom):
            from quadhil.pio import firmware_elf_path, repo_root
            transport = EmulatorTransport(Path(elf) if elf else firmware_elf_path(),
                                          Path(eeprom) if eeprom
                                          else repo_root() / DEFAULT_EMU_EEPROM)
            return msp.MspClient(transport, timeout=timeout)
        return _open(spec, timeout=timeout)
    except msp.MspError as e:
        raise CliError(str(e), EXIT_TARGET) from None
    except OSError as e:
        raise CliError(f"cannot open target {spec}: {e}", EXIT_TARGET) from None


def cmd_tune(args) -> int:
    from quadhil import experiments as ex
    from quadhil.board import msp
    from quadhil.board.gains import read_gains, write_gains
    from quadhil.cli import print_gains
    keys = tuple(k.strip() for k in args.gains.split(",") if k.strip())
    bad = [k for k in keys if k not in ex.GAIN_KEYS]
    if bad or not keys:
        raise CliError(f"--gains: unknown gain(s) {', '.join(bad) or '(none given)'}; choose "
                       f"from {', '.join(ex.GAIN_KEYS)}")
    start = _csv_assignments(args.start, "--start")
    unknown = set(start) - set(ex.GAIN_KEYS)
    if unknown:
        raise CliError(f"--start: unknown gain(s) {', '.join(sorted(unknown))}; use "
                       f"{', '.join(ex.GAIN_KEYS)}")
    bounds = {}
    for item in args.bounds:
        k, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            if not (sep and sep2):
                raise ValueError
            bounds[k.strip()] = (float(lo), float(hi))
        except ValueError:
            raise CliError(f"--bounds: expected GAIN=LOW:HIGH (factors of the default), got "
                           f"{item!r}") from None
    fixed = _fixed(args)
    dist = _disturbances(args)
    size = _size(args)
    if args.window is not None and not args.window > 0:
        raise CliError(f"--window must be > 0 s, got {args.window}")
    if args.save and args.no_write:
        raise CliError("--save and --no-write exclude each other")
    from quadhil import protocol
    loops = [lp["name"] for lp in protocol.load().loops]
    loop = args.loop or ex.AXIS_LOOP[args.axis]
    if loop not in loops:
        raise CliError(f"--loop: unknown loop {loop!r}; loops are {', '.join(loops)}")

    # Read the target's gains first: they are the start, and an unreachable target fails now
    # rather than after the tuning.
    if args.no_write:
        base = ex.default_gains()
    else:
        with open_target(args.target, args.timeout, args.elf, args.eeprom) as c:
            try:
                base = read_gains(c)
            except msp.MspError as e:
                raise CliError(f"reading gains from {args.target}: {e}", EXIT_TARGET) from None
    say = (lambda line: None) if args.json else (lambda line: print(line, flush=True))
    try:
        res = ex.tune_gains(args.axis, loop=loop, base_gains=base, start=start, keys=keys,
                            bounds=bounds, budget=args.budget, method=args.method,
                            objective=args.objective, overshoot_weight=args.overshoot_weight,
                            window=args.window, size=size, seed=args.seed, fixed=fixed,
                            elf=args.elf, executor=lambda: _executor(args), runner=RUNNER,
                            out_dir=args.out, progress=not args.quiet, report=say,
                            keep_evals=args.keep_evals, disturbances=dist)
    except ex.ExperimentError as e:
        raise CliError(str(e)) from None

    written = saved = False
    if not args.no_write:
        with open_target(args.target, args.timeout, args.elf, args.eeprom) as c:
            try:
                write_gains(c, loop, res.best)      # QH_SET_GAINS, then verified via QH_GAINS
                written = True
                if args.save:
                    c.request("EEPROM_WRITE")
                    saved = True
            except msp.MspError as e:
                raise CliError(f"writing gains to {args.target}: {e}", EXIT_TARGET) from None
    if args.json:
        print(json.dumps({**res.to_dict(), "target": None if args.no_write else args.target,
                          "written": written, "saved": saved}, indent=2, default=str))
    else:
        print(f"cost {res.start_cost:.4f} -> {res.best_cost:.4f} "
              f"({res.evaluations} runs, {res.wall_s:.1f} s)")
        print_gains({f"{loop} was": res.start, f"{loop} now": res.best})
        if written:
            print(f"written to {args.target} and verified" + ("; saved to EEPROM" if saved
                                                              else " (not saved: add --save)"))
        print(f"results: {res.out_dir}/tune.json, history.csv"
              + (f", {res.plot_path.name}" if res.plot_path else ""))
    return 0


# --- report --------------------------------------------------------------------------------------

def cmd_report(args) -> int:
    from quadhil.experiments import ExperimentError
    from quadhil.experiments.report import build_report
    out = Path(args.output)
    if args.html and out.suffix.lower() == ".md":
        out = out.with_suffix(".html")
    try:
        path = build_report(args.inputs, out, html_out=args.html or None, title=args.title)
    except ExperimentError as e:
        raise CliError(str(e)) from None
    print(path)
    return 0


COMMANDS = {"sweep": cmd_sweep, "tune": cmd_tune, "report": cmd_report}
