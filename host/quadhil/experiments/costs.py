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
from quadhil.errors import InputError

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


# The default objective's terms beyond the error measure, each per step size: the final error's
# magnitude and the swing left at the end (the record's oscillation, peak-to-peak), so that a
# tune trading a standing offset or a limit cycle for a faster rise pays for it.
STEADY_WEIGHT = 1.0
OSCILLATION_WEIGHT = 1.0


def step_cost(log, axis: str, objective: str = "itae", overshoot_weight: float = 1.0,
              steady_weight: float = STEADY_WEIGHT,
              oscillation_weight: float = OSCILLATION_WEIGHT) -> dict:
    """Cost of a step run against the ideal step (its own setpoint column), from the first row
    flown with the step command on (metrics.step_command): errors are normalized by the step
    size, so 1.0 means "never moved".
    itae = 2 / W^2 * integral of t |e| dt over the window W (1.0 for a vehicle that never moves);
    rmse = sqrt(mean(e^2)). cost = that + overshoot_weight * O / 100 + steady_weight * |final
    error| / step + oscillation_weight * oscillation / step, the last three the step record's."""
    check_objective(objective)
    t, y, sp = metrics.step_traces(log, axis)
    try:
        _, k = metrics.step_command(t, sp)
    except ValueError as e:
        raise InputError(f"{log}: {axis}: {e}") from None
    size = sp[-1] - sp[0]
    tau = t[k:] - t[k]
    e = (y[k:] - sp[k:]) / size
    if not np.all(np.isfinite(e)) or len(tau) < 2:
        return {"cost": FAIL_COST, "itae": None, "rmse": None, "overshoot_pct": None,
                "steady_error": None, "oscillation": None}
    w = tau[-1]
    itae = float(2.0 / (w * w) * _trapezoid(tau * np.abs(e), tau))
    rms = float(np.sqrt(np.mean(e * e)))
    rec = metrics.step_response(t, y, sp, axis)
    u = si_unit(axis)
    steady = abs(rec[f"final_error_{u}"]) / abs(size)
    swing = rec[f"oscillation_{u}"] / abs(size)
    base = itae if objective == "itae" else rms
    cost = base + overshoot_weight * rec["overshoot_pct"] / 100.0 + steady_weight * steady \
        + oscillation_weight * swing
    return {"cost": float(cost) if math.isfinite(cost) else FAIL_COST, "itae": itae,
            "rmse": rms, "overshoot_pct": rec["overshoot_pct"], "steady_error": steady,
            "oscillation": swing}


@dataclass(frozen=True)
class StepJudge:
    """A run's cost against the ideal step (step_cost)."""
    objective: str = "itae"
    overshoot_weight: float = 1.0
    steady_weight: float = STEADY_WEIGHT
    oscillation_weight: float = OSCILLATION_WEIGHT

    @property
    def label(self) -> str:
        return self.objective

    def columns(self, axis: str) -> tuple[str, ...]:
        return ("itae", "rmse", "overshoot_pct", "steady_error", "oscillation")

    def __call__(self, log, axis: str) -> dict:
        return step_cost(log, axis, self.objective, self.overshoot_weight, self.steady_weight,
                         self.oscillation_weight)


# A candidate that breaks a constraint costs this much more, plus CONSTRAINT_SLOPE times its
# excess over each limit as a share of the limit: any feasible candidate beats every
# infeasible one whose objective is within 1 of it, and the search still sees which way is in.
CONSTRAINT_STEP = 1.0
CONSTRAINT_SLOPE = 10.0


@dataclass(frozen=True)
class Constraints:
    """Limits the tuned gains must meet on every flight of the `axis` step: record key -> the
    largest value allowed (SI, the axis's unit; the final error by magnitude). A value of None
    (never settled) breaks its limit; flights on other axes (a cascade's inner stages) have
    none."""
    limits: tuple[tuple[str, float], ...] = ()
    axis: str | None = None

    def __bool__(self) -> bool:
        return bool(self.limits)

    def keyed(self, axis: str) -> list[tuple[str, float]]:
        """The limits with the record's keys for the axis (final_error -> final_error_rad); none
        on another axis than the constrained one."""
        if axis != self.axis:
            return []
        u = si_unit(axis)
        return [(f"{k}_{u}" if k in ("final_error", "oscillation") else k, v)
                for k, v in self.limits]

    def broken(self, record: dict, axis: str) -> list[tuple[str, float | None, float]]:
        """(key, value, limit) of each limit the record breaks."""
        return [(k, record[k], lim) for k, lim in self.keyed(axis)
                if metrics.judged(k, record[k]) > lim]

    def penalty(self, record: dict, axis: str) -> float:
        out = 0.0
        for k, v, lim in self.broken(record, axis):
            excess = 1.0 if v is None else (metrics.judged(k, v) - lim) / lim
            out += CONSTRAINT_STEP + CONSTRAINT_SLOPE * excess
        return out


@dataclass(frozen=True)
class ConstrainedJudge:
    """Another judge's cost plus the constraints' penalty, from the run's step record."""
    judge: object
    constraints: Constraints

    @property
    def label(self) -> str:
        return self.judge.label

    def columns(self, axis: str) -> tuple[str, ...]:
        return (*self.judge.columns(axis), "broken")

    def __call__(self, log, axis: str) -> dict:
        out = dict(self.judge(log, axis))
        rec = metrics.step_metrics(log, axis)
        broken = self.constraints.broken(rec, axis)
        out["cost"] = out["cost"] + self.constraints.penalty(rec, axis)
        out["broken"] = ", ".join(k for k, _, _ in broken) or None
        return out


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
