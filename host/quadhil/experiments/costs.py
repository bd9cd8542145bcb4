"""The step an experiment flies on an axis, the traces of it in a run log, its cost against the
ideal step or a recorded trace (what tuning minimizes)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadhil import axes
from quadhil.analysis import metrics
from quadhil.analysis.metrics import load_trace, si_unit
from quadhil.analysis.traces import column_trace
from quadhil.experiments.errors import ExperimentError
from quadhil.scenario import Disturbances, Scenario, step

FAIL_COST = 1000.0          # cost of a run that failed or whose trace is not finite
OBJECTIVES = ("itae", "rmse")
_trapezoid = np.trapezoid if hasattr(np, "trapezoid") else np.trapz     # numpy < 2: trapz


def check_axis(name: str) -> axes.Axis:
    try:
        return axes.get(name)
    except ValueError as e:
        raise ExperimentError(str(e)) from None


def check_objective(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise ExperimentError(f"unknown objective {objective!r}; use one of "
                              f"{', '.join(OBJECTIVES)}")
    return objective


def axis_trace(log, axis: str):
    """The axis's state trace of a run: log is its CSV path or the RunTraces its worker read."""
    return column_trace(log, axes.get(axis).column)


def setpoint_trace(log, axis: str):
    return column_trace(log, axes.get(axis).setpoint_column)


def step_columns(axis: str) -> tuple[str, str]:
    """The log columns every step metric of the axis reads (for RunTask.traces)."""
    a = axes.get(axis)
    return a.column, a.setpoint_column


def step_cost(log, axis: str, objective: str = "itae", overshoot_weight: float = 1.0) -> dict:
    """Cost of a step run against the ideal step (its own setpoint column), from the first row
    flown with the step command on (metrics.step_command): errors are normalized by the step
    size, so 1.0 means "never moved".
    itae = 2 / W^2 * integral of t |e| dt over the window W (1.0 for a vehicle that never moves);
    rmse = sqrt(mean(e^2)). cost = that + overshoot_weight * O / 100, O the step record's."""
    check_objective(objective)
    t, y, sp = metrics.step_traces(log, axis)
    try:
        _, k = metrics.step_command(t, sp)
    except ValueError as e:
        raise ValueError(f"{log}: {axis}: {e}") from None
    size = sp[-1] - sp[0]
    tau = t[k:] - t[k]
    e = (y[k:] - sp[k:]) / size
    if not np.all(np.isfinite(e)) or len(tau) < 2:
        return {"cost": FAIL_COST, "itae": None, "rmse": None, "overshoot_pct": None}
    w = tau[-1]
    itae = float(2.0 / (w * w) * _trapezoid(tau * np.abs(e), tau))
    rms = float(np.sqrt(np.mean(e * e)))
    os_pct = metrics.step_response(t, y, sp, axis)["overshoot_pct"]
    base = itae if objective == "itae" else rms
    cost = base + overshoot_weight * os_pct / 100.0
    return {"cost": float(cost) if math.isfinite(cost) else FAIL_COST, "itae": itae,
            "rmse": rms, "overshoot_pct": os_pct}


@dataclass(frozen=True)
class StepJudge:
    """A run's cost against the ideal step (step_cost)."""
    objective: str = "itae"
    overshoot_weight: float = 1.0

    @property
    def label(self) -> str:
        return self.objective

    def columns(self, axis: str) -> tuple[str, ...]:
        return ("itae", "rmse", "overshoot_pct")

    def __call__(self, log, axis: str) -> dict:
        return step_cost(log, axis, self.objective, self.overshoot_weight)


@dataclass(frozen=True)
class ReferenceJudge:
    """A run's cost = its RMSE (rad or m) to a recorded trace after the paper's preprocessing
    (metrics.compare: each onset-aligned, windowed, resampled to 100 Hz), and nothing else."""
    path: str
    trace: tuple

    label = "reference"

    def columns(self, axis: str) -> tuple[str, ...]:
        return (f"ref_rmse_{si_unit(axis)}", "ref_r")

    def __call__(self, log, axis: str) -> dict:
        target = float(setpoint_trace(log, axis)[1][-1])
        c = metrics.compare(axis_trace(log, axis), self.trace, axis, target=target)
        ok = math.isfinite(c.rmse)
        return {"cost": c.rmse if ok else FAIL_COST, f"ref_rmse_{si_unit(axis)}": c.rmse,
                "ref_r": c.r}


def load_reference(path, axis: str, column: str | None = None) -> ReferenceJudge:
    """The recorded trace to match: a CSV with a time column and the axis's column (or
    `column`) in SI units, which must move (the comparison aligns at motion onset)."""
    col = column or axes.get(axis).column
    try:
        trace = load_trace(path, value_col=col)
    except OSError as e:
        raise ExperimentError(f"--reference {path}: cannot read: {e.strerror or e}") from None
    except ValueError as e:         # names the file, line and column
        raise ExperimentError(f"--reference: {e}") from None
    try:
        metrics.prepare(*trace, axis)
    except ValueError as e:
        raise ExperimentError(f"--reference {path}: column '{col}': {e}") from None
    return ReferenceJudge(str(path), trace)


def step_scenario(axis: str, size: float | None, window: float | None, seed: int,
                  disturbances=None) -> Scenario:
    """The paper's step for the axis (scenario.step: size and window overridable), checked."""
    w = axes.get(axis).window_s if window is None else window
    if w <= 0:
        raise ExperimentError(f"--window must be > 0 s, got {w:g}")
    if size is not None and (not math.isfinite(size) or size == 0):
        raise ExperimentError(f"--size must be a non-zero number, got {size!r}")
    sc = step(axis, size=size, window=w, seed=seed,
              disturbances=disturbances or Disturbances())
    for _, sp in sc.schedule:
        try:
            sp.msp()            # the setpoints must fit the wire format (QH_SETPOINT)
        except ValueError as e:
            raise ExperimentError(f"--size: {e}") from None
    return sc
