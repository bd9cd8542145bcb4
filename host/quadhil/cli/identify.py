"""`quadhil identify` (fit plant parameters to a recorded flight) and `quadhil verify` (the
paper's verification of a measured step as one command)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from quadhil import axes
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import warn
from quadhil.cli.values import InputFile, Number
from quadhil.identify import INPUTS, SEGMENT_S
from quadhil.vehicle.params import PARAMS, ROTOR_PARAMS

# The fit, the replay and the reports (numpy, scipy, matplotlib) load in the commands.

SEGMENT = Number("--segment", 0, 60, lo_open=True, unit="s")

IDENTIFY_EPILOG = f"""\
examples:
  quadhil identify runs/step-x.csv --params kx,kz,mass,cy,iyy
  quadhil identify flight.csv --params kx,ky,kz,tau --start kx=2 --json
  quadhil identify runs/hil-step-pitch.csv --params cy,iyy --no-confirm

Parameters: {', '.join(PARAMS)} (any case). The log is a CSV with t_s, the state columns
and the motor pulses m1_us..m4_us (replayed through rotors, load cell and body: every parameter)
or the wrench fx_N..mz_Nm (through the rigid body: no tau, kt). A parameter the log does not
determine is reported as not identifiable. With motor pulses alone, forces are only known up to
a scale: mass, kt and drag together form a flat direction, so fit mass or kt, not both.
Outputs in OUT: identify.json, identify.md, residuals.png and the closed-loop runs."""

VERIFY_EPILOG = """\
examples:
  quadhil verify measured.csv --axis x
  quadhil verify measured.csv --axis x --sweep kx=0.65,1,1.25,1.5,2,5 --html
  quadhil verify flight.csv --axis pitch --identify cy,iyy

measured.csv: a time column and the axis's value in the run log's SI units (rad; m, z down);
--identify also needs the flight's states and inputs (see quadhil identify --help)."""


def register(sub) -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    i = sub.add_parser("identify", help="fit plant parameters to a recorded flight",
                       description="Replay a flight log's inputs through the dynamics open loop,\n"
                                   "fit the chosen parameters (least squares, robust loss,\n"
                                   "bounds), report their intervals, correlations and\n"
                                   "identifiability, then fly the log's scenario with the\n"
                                   "firmware before and after.",
                       epilog=IDENTIFY_EPILOG, formatter_class=fmt)
    i.add_argument("flight", metavar="LOG.csv", type=InputFile("LOG.csv"), help="flight log")
    i.add_argument("--params", required=True, help="comma-separated parameters to fit")
    i.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                   help="start value of a fitted parameter (default: the model's); repeatable")
    i.add_argument("--input", choices=INPUTS,
                   help="what to replay (default: motors when the log has them, else wrench)")
    i.add_argument("--segment", type=SEGMENT, default=SEGMENT_S,
                   help=f"s of open-loop replay from each logged state (default {SEGMENT_S:g})")
    opt.add_dof_option(i)
    i.add_argument("--axis", choices=axes.NAMES,
                   help="axis of the closed-loop table (default: the log's step axis); a log "
                        "without a sidecar scenario flies the paper's step on it")
    i.add_argument("--no-confirm", action="store_true", help="skip the closed-loop flights")
    opt.add_out_option(i, "output folder (default: runs/identify-LOG)")
    opt.add_elf_option(i)
    opt.add_json_option(i)
    i.set_defaults(func=cmd_identify)

    v = sub.add_parser("verify", help="the paper's verification of a measured step",
                       description="Fly the HIL simulation of a measured step, optionally with\n"
                                   "identified or swept coefficients, and write the Tables 2-5\n"
                                   "layout and overlay plot in Markdown (and HTML).",
                       epilog=VERIFY_EPILOG, formatter_class=fmt)
    v.add_argument("measured", metavar="measured.csv", type=InputFile("measured.csv"),
                   help="the measured step")
    v.add_argument("--axis", required=True, choices=axes.NAMES, help="the step's axis")
    v.add_argument("--ref-column", metavar="COL",
                   help="value column of measured.csv (default: the axis's state column, else "
                        "the first non-time column)")
    v.add_argument("--identify", metavar="PARAMS", help="comma-separated parameters to "
                                                       "identify from the measured flight")
    v.add_argument("--sweep", metavar="NAME=V1,V2,...", help="a sweep as `quadhil sweep` takes")
    opt.add_step_options(v)
    v.add_argument("--html", action="store_true", help="also write verify.html")
    opt.add_board_image_options(v)
    opt.add_out_option(v, "output folder (default: runs/verify-AXIS)")
    opt.add_elf_option(v)
    opt.add_json_option(v)
    v.set_defaults(func=cmd_verify)


def parse_params(text: str, option: str) -> list[str]:
    names = [n for n in (s.strip() for s in text.split(",")) if n]
    if not names:
        raise CliError(f"{option}: no parameter named in {text!r}")
    from quadhil.identify import replay
    try:
        out = list(dict.fromkeys(replay.canonical(n) for n in names))
    except ValueError as e:
        raise CliError(f"{option}: {e}") from None
    return out


def start_values(items: list[str], names: list[str]) -> dict[str, float]:
    from quadhil.identify import replay
    start = replay.defaults()
    for key, value in opt.parse_assignments(items, "--start").items():
        try:
            name = replay.canonical(key)
        except ValueError as e:
            raise CliError(f"--start: {e}") from None
        if name not in names:
            raise CliError(f"--start {key}: not among --params")
        if value <= 0:
            raise CliError(f"--start {key}={value:g}: must be > 0")
        start[name] = value
    return start


def load_log(path: str, names: list[str], wanted: str | None):
    from quadhil.identify import flightlog
    try:
        log = flightlog.load(path)
        kind = log.input_kind(wanted)
    except OSError as e:
        raise CliError(f"LOG.csv {path}: {e.strerror or e}") from None
    except ValueError as e:
        raise CliError(str(e)) from None
    rotor = [n for n in names if n in ROTOR_PARAMS]
    if kind == "wrench" and rotor:
        raise CliError(f"{', '.join(rotor)}: act on the rotors, which a wrench replay does not "
                       f"model; {path} needs the motor pulses m1_us..m4_us")
    return log, kind


def closed_loop_gains(meta: dict) -> str:
    """Which gains the closed-loop check flies (confirm flies the record's), in a line; a log
    whose record holds none is warned about."""
    if isinstance(meta.get("gains"), dict):
        source = meta.get("gains_source") or {}
        where = source.get("path") or source.get("kind") or "the log's record"
        return f"the log's gains ({source.get('kind', 'recorded')}: {where})"
    warn("the log's record holds no gains: the closed-loop check flies the firmware's factory "
         "gains, which need not be the ones the log flew")
    return "the firmware's factory gains (the log's record holds none)"


def cmd_identify(args) -> int:
    from quadhil.identify import confirm, fit, replay, report
    names = parse_params(args.params, "--params")
    start = start_values(args.start, names)
    if args.dof is not None and (not args.dof or set(args.dof) - set("xyzrpy")):
        raise CliError(f"--dof {args.dof!r}: expected a subset of xyzrpy")
    log, kind = load_log(args.flight, names, args.input)
    out = Path(args.out or f"runs/identify-{log.path.stem}")
    axis = args.axis or log.meta.get("step_axis")
    scenario = None
    if not args.no_confirm:
        scenario = confirm.scenario_for(log.meta, axis)
        axis = axis or (scenario.step_axis if scenario else None)
        elf = str(opt.elf_path(args))
    out.mkdir(parents=True, exist_ok=True)
    rp = replay.Replay(log, kind, args.segment, args.dof)
    result = fit.identify(rp, names, start)
    png = report.residual_plot(rp, start, {**start, **result.values}, out / "residuals.png")
    confirmation, skipped = None, None
    if args.no_confirm:
        skipped = "skipped (--no-confirm)"
    elif scenario is None or axis is None:
        skipped = "skipped: the log's sidecar holds no scenario; give --axis to fly its step"
    else:
        confirmation = confirm.confirm(log.path, log.meta, scenario, axis,
                                       {"start": start, "identified": {**start, **result.values}},
                                       out, elf)
    gains_note = closed_loop_gains(log.meta) if confirmation else None
    files = {"residuals": str(png), "json": str(out / "identify.json"),
             "markdown": str(out / "identify.md")}
    summary = report.as_json(result, confirmation, files)
    summary["closed_loop_note"] = skipped
    summary["closed_loop_gains"] = gains_note
    (out / "identify.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "identify.md").write_text(
        report.document(result, log.path, [(png, "replay residuals")], confirmation).markdown(out))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(report.text(result, confirmation))
        if skipped:
            print(f"closed loop: {skipped}")
        else:
            print(f"closed loop flew: {gains_note}")
        print(f"report:   {out / 'identify.md'}")
    return 0


def cmd_verify(args) -> int:
    from quadhil.experiments.params import parse_sweep_spec
    from quadhil.identify import report, verify as verification
    names = parse_params(args.identify, "--identify") if args.identify else None
    spec = parse_sweep_spec(args.sweep) if args.sweep else None
    size = opt.step_size(args.axis, args.size)
    window = opt.check_window(args.window)
    if names:
        load_log(args.measured, names, None)
    out = Path(args.out or f"runs/verify-{args.axis}")
    board = opt.board_image(args)
    res = verification.verify(Path(args.measured), args.axis, out, str(opt.elf_path(args)),
                              ref_column=args.ref_column, identify=names, sweep=spec, size=size,
                              window=window, html=args.html, board=board)
    if args.json:
        print(json.dumps(json.loads(res.files["json"].read_text()), indent=2))
        return 0
    for line in report.aligned(*report.comparison_table([(t, k, c) for t, k, c, _ in res.rows])):
        print(line)
    print(f"best:     {res.best[0]} ({res.best[1]})")
    print(f"gains:    {board.kind}" + (f" {board.path}" if board.path else ""))
    print(f"report:   {res.files['markdown']}")
    return 0
