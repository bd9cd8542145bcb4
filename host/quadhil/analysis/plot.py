"""PNG plots of run logs: step responses in the style of the paper's Figures 8-11, sweep
overlays, and any log columns over time. Renders with matplotlib's Agg canvas directly (no
pyplot), so it needs no display and leaves matplotlib's global backend alone."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from quadhil import axes
from quadhil.analysis.metrics import check_axis, load_trace, motion_onset
from quadhil.loop.runlog import AXIS_COLUMNS
from quadhil.errors import InputError


def display(axis: str, y) -> np.ndarray:
    """Values as plotted, as every text output shows them (axes.Axis.display_value): angles in
    degrees, z as altitude = -z, x and y unchanged (m)."""
    return axes.get(axis).display_value(np.asarray(y, dtype=float))


def axis_label(axis: str) -> str:
    a = axes.get(axis)
    return f"{a.label} ({a.unit})"


def onset(source, t, y) -> float:
    try:
        return motion_onset(t, y)
    except ValueError as e:
        raise InputError(f"{source}: cannot align traces: {e}") from e


def run_name(log_csv: Path) -> str:
    """The sidecar's "name" if it has one, else the log's file stem."""
    sidecar = log_csv.with_suffix(".json")
    if sidecar.exists():
        name = json.loads(sidecar.read_text()).get("name")
        if name:
            return str(name)
    return log_csv.stem


def new_axes(ylabel: str, title: str):
    fig = Figure(figsize=(8, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    return fig, ax


def save(fig: Figure, out_png) -> Path:
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png)
    return out_png


def step_plot(log_csv, axis: str, out_png, reference=None) -> Path:
    """Actual (solid), desired (dashed) and, if given, reference (dotted) trace of one axis over
    the log's time. reference is a CSV trace in the log's units (rad, m, z down), read with
    metrics.load_trace(reference, axis=axis) and shifted in time so its motion onset coincides
    with the log's."""
    return overlay_plot([("actual", log_csv)], axis, out_png, reference,
                        title=f"{check_axis(axis)} step: {run_name(Path(log_csv))}")


def overlay_plot(runs, axis: str, out_png, reference=None, title: str | None = None) -> Path:
    """Actual traces of several runs, [(label, log_csv), ...], e.g. a drag sweep, with the first
    run's desired trace and an optional reference trace. Every trace after the first is shifted
    in time so its motion onset coincides with the first run's."""
    state_col, sp_col = AXIS_COLUMNS[check_axis(axis)]
    runs = [(label, Path(csv)) for label, csv in runs]
    if not runs:
        raise InputError("overlay_plot needs at least one run")
    names = dict.fromkeys(run_name(csv) for _, csv in runs)  # distinct, in run order
    fig, ax = new_axes(axis_label(axis), title or f"{axis} step: {', '.join(names)}")
    traces = [(label, csv, *load_trace(csv, value_col=state_col)) for label, csv in runs]
    # A single run without a reference is plotted on its own time base and need not move.
    align = len(traces) > 1 or reference is not None
    t0 = onset(*traces[0][1:]) if align else 0.0
    for label, csv, t, y in traces:
        shift = t0 - onset(csv, t, y) if align else 0.0
        ax.plot(t + shift, display(axis, y), label=label)
    t_sp, sp = load_trace(runs[0][1], value_col=sp_col)
    ax.step(t_sp, display(axis, sp), where="post", linestyle="--", color="k", label="desired")
    if reference is not None:
        t, y = load_trace(reference, axis=axis)
        ax.plot(t + t0 - onset(reference, t, y), display(axis, y), linestyle=":", color="C3",
                label=f"reference ({Path(reference).stem})")
    ax.legend()
    return save(fig, out_png)


def plot_log(log_csv, columns, out_png) -> Path:
    """One panel per log column against t_s, in the column's own units (its name's suffix)."""
    columns = list(columns)
    if not columns:
        raise InputError("plot_log needs at least one column")
    fig = Figure(figsize=(8, 2.2 * len(columns) + 0.8), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(columns), 1, sharex=True, squeeze=False)[:, 0]
    for ax, col in zip(axes, columns):
        t, y = load_trace(log_csv, value_col=col)
        ax.plot(t, y)
        ax.set_ylabel(col)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(run_name(Path(log_csv)))
    fig.tight_layout()
    return save(fig, out_png)
