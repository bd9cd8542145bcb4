"""What an identification tells its reader: the estimates with their 95 % intervals and whether
the log determines them, the strong correlations, the flat directions, the replay's state error
before and after, the closed-loop table (RMSE, R, O, f_med) before and after, and the residual
plots; as text for the terminal, JSON for scripts and a Markdown/HTML document."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from quadhil import state
from quadhil.experiments.document import Doc
from quadhil.identify.fit import FitResult
from quadhil.identify.replay import Replay

STRONG_CORRELATION = 0.9


def _g(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else "inf"


def estimate_rows(fit: FitResult) -> list[list[str]]:
    rows = []
    for e in fit.estimates:
        lo, hi = e.ci95
        ci = f"[{_g(lo)}, {_g(hi)}]" if math.isfinite(e.sigma) else "unbounded"
        rows.append([e.name, _g(e.start), _g(e.value), ci,
                     "yes" if e.identifiable else f"NO: {e.reason}"])
    return rows


def correlated_pairs(fit: FitResult) -> list[tuple[str, str, float]]:
    names, c = fit.names, fit.correlation
    return [(names[i], names[j], float(c[i, j])) for i in range(len(names))
            for j in range(i + 1, len(names))
            if np.isfinite(c[i, j]) and abs(c[i, j]) >= STRONG_CORRELATION]


def flat_text(fit: FitResult) -> list[str]:
    return [", ".join(f"{n} {v:+.2f}" for n, v in d["loadings"].items())
            + f" (singular value ratio {d['ratio']:.1e}): only combinations across this "
            "direction are determined; fix one of them" for d in fit.flat]


def text(fit: FitResult, confirmation=None) -> str:
    lines = aligned(["parameter", "start", "estimate", "95 % interval", "identifiable"],
                    estimate_rows(fit))
    lines.append(f"replay:   {fit.kind}, {fit.segments} segments, {fit.nfev} evaluations, "
                 f"{fit.wall_s:.1f} s")
    lines.append("state RMS before -> after: " + ", ".join(
        f"{n} {b:.3g}->{a:.3g}" for n, b, a in zip(state.NAMES, fit.rms_before, fit.rms_after)
        if b > 0))
    lines += [f"correlated: {a}-{b} {r:+.2f}" for a, b, r in correlated_pairs(fit)]
    lines += [f"flat direction: {t}" for t in flat_text(fit)]
    lines += [f"warning: {w}" for w in fit.warnings]
    if confirmation is not None:
        lines += ["", f"closed loop with the firmware, {confirmation.axis} trace against the log:"]
        lines += aligned(*comparison_table(confirmation.rows))
    return "\n".join(lines)


def aligned(header: list[str], rows: list[list[str]]) -> list[str]:
    """A table as text lines, columns padded."""
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    return ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [header] + rows]


def as_json(fit: FitResult, confirmation=None, files: dict | None = None) -> dict:
    out = {"parameters": {e.name: e.as_dict() for e in fit.estimates},
           "correlation": {a: {b: (None if not np.isfinite(fit.correlation[i, j])
                                   else float(fit.correlation[i, j]))
                               for j, b in enumerate(fit.names)}
                           for i, a in enumerate(fit.names)},
           "flat_directions": fit.flat, "warnings": fit.warnings, "input": fit.kind,
           "segments": fit.segments, "evaluations": fit.nfev, "wall_s": fit.wall_s,
           "state_rms_before": dict(zip(state.COLUMNS, map(float, fit.rms_before))),
           "state_rms_after": dict(zip(state.COLUMNS, map(float, fit.rms_after))),
           "files": files or {}}
    if confirmation is not None:
        out["closed_loop"] = {"axis": confirmation.axis,
                              "runs": {k: c.to_row() for k, c in
                                       confirmation.comparisons.items()},
                              "logs": {k: str(p) for k, p in confirmation.logs.items()}}
    return out


def residual_plot(replay: Replay, before: dict, after: dict, out_png: Path) -> Path:
    """Each state component's replay error over time, at the start values and identified."""
    from matplotlib.figure import Figure
    t = replay.log.t[replay.predicted]
    fig = Figure(figsize=(12, 9))
    axs = fig.subplots(4, 3, sharex=True)
    for label, values, style in (("start", before, dict(color="0.6")),
                                 ("identified", after, dict(color="C0"))):
        e = replay.errors(values)
        for i, ax in enumerate(axs.ravel()):
            ax.plot(t, e[:, i], lw=0.8, label=label, **style)
    for i, ax in enumerate(axs.ravel()):
        ax.set_title(f"{state.COLUMNS[i]} error", fontsize=9)
        ax.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8)
    fig.suptitle(f"replay residuals: {replay.log.path.name} ({replay.segments} segments)")
    fig.tight_layout()
    fig.savefig(out_png, dpi=90)
    return out_png


def document(fit: FitResult, log: Path, plots: list[tuple[Path, str]],
             confirmation=None) -> Doc:
    doc = Doc(f"Identification: {log.name}")
    doc.p(f"Replay of the logged {fit.kind} through the dynamics, {fit.segments} segments, "
          f"{fit.nfev} evaluations in {fit.wall_s:.1f} s. Intervals from the Jacobian at the "
          "optimum, clustered by segment; they cover the noise, not the bias a closed loop "
          "gives an output-error fit.")
    doc.table(["Parameter", "Start", "Estimate", "95 % interval", "Identifiable"],
              estimate_rows(fit))
    pairs = correlated_pairs(fit)
    if pairs:
        doc.h(1, "Correlations")
        doc.table(["A", "B", "r"], [[a, b, f"{r:+.2f}"] for a, b, r in pairs])
    if fit.flat or fit.warnings:
        doc.h(1, "Warnings")
        doc.items([f"flat direction: {t}" for t in flat_text(fit)] + fit.warnings)
    doc.h(1, "Replay state error (RMS)")
    doc.table(["State", "Start", "Identified"],
              [[n, f"{b:.3g}", f"{a:.3g}"] for n, b, a in
               zip(state.COLUMNS, fit.rms_before, fit.rms_after)])
    if confirmation is not None:
        doc.h(1, f"Closed loop with the firmware ({confirmation.axis})")
        rows = confirmation.rows
        best = min(range(len(rows)), key=lambda i: rows[i][2].rmse)
        doc.table(*comparison_table(rows), bold={best})
    for path, caption in plots:
        doc.img(path, caption)
    return doc


def comparison_table(rows) -> tuple[list[str], list[list[str]]]:
    """The paper's Tables 2-5 layout for [(trial, coefficient, Comparison)]: the trial rows and
    the reference's own O and f_med."""
    angle = rows[0][2].unit == "rad"
    scale, unit = (180 / math.pi, "deg") if angle else (1.0, "m")

    def num(v):
        return "-" if v is None else f"{v:.2f}"
    header = ["Trial", "Coefficient", f"RMSE ({unit})", "R", "O (%)", "f_med (Hz)"]
    body = [[str(t), str(k), f"{c.rmse * scale:.3f}", f"{c.r:.3f}", num(c.overshoot_a_pct),
             f"{c.fmed_a_hz:.2f}"] for t, k, c in rows]
    c = rows[0][2]
    body.append(["Reference", "-", "-", "-", num(c.overshoot_b_pct), f"{c.fmed_b_hz:.2f}"])
    return header, body
