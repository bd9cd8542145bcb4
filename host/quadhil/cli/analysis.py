"""`quadhil plot` and `quadhil compare`: plots of a run log, the paper's metrics between two
traces."""

from __future__ import annotations

import json
import math
from pathlib import Path

from quadhil import axes
from quadhil import scenario as sc
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.output import comparison_lines
from quadhil.cli.values import InputFile, Quantity


def register(sub) -> None:
    pl = sub.add_parser("plot", help="plot a run log")
    pl.add_argument("log", type=InputFile("LOG"))
    pl.add_argument("--axis", default="pitch", choices=axes.NAMES,
                    help="the step plot's axis (default pitch)")
    pl.add_argument("--columns", help="comma-separated columns instead of a step plot")
    pl.add_argument("--reference", type=InputFile("--reference"),
                    help="reference trace CSV to overlay")
    opt.add_out_option(pl, "PNG file (default: the log's name with .png)", file=True)
    pl.set_defaults(func=cmd_plot)

    c = sub.add_parser("compare", help="paper metrics between two traces: RMSE, R, O, f_med")
    c.add_argument("a", type=InputFile("A"))
    c.add_argument("b", type=InputFile("B"))
    c.add_argument("--axis", required=True, choices=axes.NAMES)
    c.add_argument("--column", help="value column (default: the axis's state column)")
    c.add_argument("--column-b", help="value column in B if it differs")
    c.add_argument("--setpoint", type=Quantity("--setpoint"),
                   help="the step's final setpoint for overshoot: deg for angles, m for positions "
                        "(z as altitude), or with a unit (0.26rad) (default: A's last setpoint)")
    opt.add_json_option(c)
    c.set_defaults(func=cmd_compare)


def cmd_plot(args) -> int:
    from quadhil.analysis import plot
    out = Path(args.out) if args.out else Path(args.log).with_suffix(".png")
    if args.columns:
        plot.plot_log(args.log, args.columns.split(","), out)
    else:
        plot.step_plot(args.log, args.axis, out, reference=args.reference)
    print(out)
    return 0


def cmd_compare(args) -> int:
    import numpy as np

    from quadhil.analysis import metrics
    limit, axis = sc.wire_limit(args.axis), axes.get(args.axis)
    setpoint = None
    if args.setpoint is not None:
        try:
            setpoint = axis.si(*args.setpoint, "--setpoint", value_of_column=True)
        except ValueError as e:
            raise CliError(str(e)) from None
        if abs(setpoint) > limit:
            raise CliError(f"--setpoint must be within +-{axis.display(limit):.4g} {axis.unit} "
                           f"(the {args.axis} setpoint's wire range), got "
                           f"{args.setpoint[0]:g}{args.setpoint[1] or ''}")
    ta = metrics.load_trace(args.a, value_col=args.column, axis=args.axis)
    tb = metrics.load_trace(args.b, value_col=args.column_b or args.column, axis=args.axis)
    if setpoint is None:
        try:
            setpoint = metrics.load_trace(args.a,
                                          value_col=axes.get(args.axis).setpoint_column)[1][-1]
        except ValueError:          # a measured trace has no setpoint column
            setpoint = None
    with np.errstate(all="ignore"):     # an overflow is reported below, not warned about
        row = metrics.compare(ta, tb, args.axis, target=setpoint).to_row()
    check_finite(row, {args.a: ta[1], args.b: tb[1]})
    print(json.dumps(row, indent=2) if args.json else "\n".join(comparison_lines(row)))
    return 0


def check_finite(row: dict, traces: dict) -> None:
    """A comparison whose RMSE or R is not a number is refused, saying why: values so large their
    squares overflow, or a trace that never moves (R is then undefined)."""
    bad = [k for k in ("rmse", "r") if isinstance(row.get(k), float) and not math.isfinite(row[k])]
    if not bad:
        return
    import numpy as np
    with np.errstate(all="ignore"):
        big = {p: float(np.max(np.abs(y))) for p, y in traces.items()}
        flat = [p for p, y in traces.items() if np.ptp(y) == 0]
    why = (f"{', '.join(flat)} never changes, so R is undefined" if flat and bad == ["r"] else
           "the traces' values overflow a double (largest |value| "
           f"{max(big.values()):.3g})")
    raise CliError(f"compare: {' and '.join(f'{k} {row[k]}' for k in bad)}: {why}")
