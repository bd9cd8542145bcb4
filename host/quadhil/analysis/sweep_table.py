"""The drag-sweep table of the paper's Tables 2-5: a line per trial of metrics.Comparison rows."""

from __future__ import annotations

import math
import numbers

from quadhil.analysis.metrics import ANGLE_AXES
from quadhil.errors import InputError


def sweep_table(rows, markdown: bool = False, reference_label: str = "Experimental") -> str:
    """The paper's table: one line per (trial, coefficient, Comparison) in rows, then a line for
    the shared trace B (its O and f_med only). Angles are shown in degrees, values to 2
    decimals. The row with the lowest RMSE is marked: " *" in text, bold in Markdown."""
    rows = list(rows)
    if not rows:
        raise InputError("sweep_table needs at least one row")
    axes = {c.axis for _, _, c in rows}
    if len(axes) != 1:
        raise InputError(f"sweep_table rows mix axes: {', '.join(sorted(axes))}")
    scale, unit = (180.0 / math.pi, "deg") if rows[0][2].axis in ANGLE_AXES else (1.0, "m")
    best = min(range(len(rows)), key=lambda i: rows[i][2].rmse)

    def num(v, spec=".2f"):
        return "-" if v is None else format(v, spec) if isinstance(v, numbers.Real) else str(v)

    header = ["Trial", "Coefficient", f"RMSE ({unit})", "R", "O (%)", "f_med (Hz)"]
    body = [[str(trial), num(coef, "g"), num(c.rmse * scale), num(c.r), num(c.overshoot_a_pct),
             num(c.fmed_a_hz)] for trial, coef, c in rows]
    ref = rows[0][2]
    body.append([reference_label, "-", "-", "-", num(ref.overshoot_b_pct), num(ref.fmed_b_hz)])
    if markdown:
        body[best] = [f"**{c}**" for c in body[best]]
        lines = [header, ["---"] * len(header)] + body
        return "\n".join("| " + " | ".join(r) + " |" for r in lines) + "\n\nBold: lowest RMSE.\n"
    body[best][0] += " *"
    widths = [max(len(r[i]) for r in [header] + body) for i in range(len(header))]

    def line(r):
        # Trial names left-aligned, numbers right-aligned so the decimal points line up.
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(r, widths)))
    lines = [header, ["-" * w for w in widths]] + body
    return "\n".join(line(r) for r in lines) + "\n* lowest RMSE\n"
