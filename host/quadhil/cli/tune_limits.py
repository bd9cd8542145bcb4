"""What `quadhil tune` is held to, as options: the constraints on the --axis step and the
margins of the tuned loops (experiments.tune_limits), and the question before a real board is
written."""

from __future__ import annotations

from quadhil import axes
from quadhil.cli import options as opt
from quadhil.cli.values import Number


def add_options(t) -> None:
    """The constraint and margin options of `tune`."""
    c = t.add_argument_group("constraints on the --axis step (met by the tuned gains, or exit 1)")
    c.add_argument("--max-overshoot", type=Number("--max-overshoot", 0, 1000, lo_open=True,
                                                  unit="%"), metavar="PCT",
                   help="largest overshoot, %%")
    c.add_argument("--max-settling", type=Number("--max-settling", 0, 3600, lo_open=True,
                                                 unit="s"), metavar="S",
                   help="longest settling time into the axis's band, s")
    c.add_argument("--max-final-error", type=Number("--max-final-error", 0, 1000, lo_open=True),
                   metavar="E", help="largest |final error|: deg for an angle, m for a position")
    c.add_argument("--min-phase-margin", type=Number("--min-phase-margin", 0, 180, lo_open=True,
                                                     unit="deg"), metavar="DEG",
                   help="least phase margin of each tuned loop (every candidate flies a probe "
                        "of it, as `quadhil freq` does)")
    c.add_argument("--min-gain-margin", type=Number("--min-gain-margin", 0, 100, lo_open=True,
                                                    unit="dB"), metavar="DB",
                   help="least gain margin of each tuned loop, likewise")


def margins(args) -> dict:
    """--min-phase-margin, --min-gain-margin as tune's margins."""
    return {"phase_margin_deg": args.min_phase_margin, "gain_margin_db": args.min_gain_margin}


def constraints(args) -> dict:
    """--max-overshoot, --max-settling, --max-final-error as tune's constraints (SI)."""
    error = args.max_final_error
    if error is not None:
        error = axes.get(args.axis).from_display(error)
    return {"overshoot_pct": args.max_overshoot, "settling_time_s": args.max_settling,
            "final_error": error}


def write_confirmation(args):
    """Checked before anything flies: writing the result to a real board needs a yes on the
    terminal or --yes (as `hil` arms); the emulated board needs neither. Returns the question
    confirm(gain_file), asked once the tuning is done."""
    if args.target == "emu" or args.yes:
        return lambda gain_file: None
    opt.check_confirmable(args.yes, f"tune writes its gains to {args.target}: confirm on a "
                                    "terminal, or pass --yes (or --no-write)")
    return lambda gain_file: opt.confirm(
        f"write the tuned gains to {args.target}? [y/N] ",
        f"not written to {args.target}: not confirmed (the gains are in {gain_file})")
