"""Step-response metrics: the one record of a step run's figures (step_metrics) that every output
prints or stores, and the paper's comparison (section II.C): truncate each trace to its motion
onset, window it per axis, resample to 100 Hz, then RMSE, Pearson R, percent overshoot O and
median power frequency f_med.

Traces are (t, y) numpy arrays in the run log's SI units (rad, m, z down)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from quadhil import axes
# The trace reader, in traces.py so that pool workers read their logs back without scipy
from quadhil.analysis.traces import (TIME_NAMES, check_axis, column_index,  # noqa: F401
                                     column_trace, load_trace, parse_cell)
from quadhil.errors import InputError

# Seconds after motion onset that capture the transient (paper: 5 s yaw and pitch, 14 s z,
# 10 s x; roll and y follow pitch and x by symmetry).
WINDOW_S = {n: a.window_s for n, a in axes.AXES.items()}
ANGLE_AXES = axes.ANGLE_AXES
RESAMPLE_HZ = 100.0
ONSET_FRACTION = 0.02


def motion_onset(t, y, step: float | None = None, fraction: float = ONSET_FRACTION,
                 threshold: float | None = None, commanded_at: float | None = None) -> float:
    """Time of the first sample that has moved more than a threshold from y[0].

    The threshold is `threshold` (absolute, in y's units) if given, else fraction * |step|
    (2 % by default). With a signed step only motion in the step's direction counts (the
    paper: "began moving in the desired direction"); without one, step defaults to the largest
    excursion max|y - y[0]| in either direction. commanded_at (s, on t's time base): the search
    starts at the step command and motion counts from the value there, so a hold that wandered
    before the command does not trip it."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if commanded_at is not None:
        start_value(t, y, commanded_at)         # refuses a trace that ends before it
        keep = t >= commanded_at
        t, y = t[keep], y[keep]
    dev = y - y[0]
    if step is None:
        dev = np.abs(dev)
        step = dev.max()
    else:
        dev = dev * np.sign(step)
    thr = fraction * abs(step) if threshold is None else threshold
    moved = dev > thr
    if not moved.any():
        raise InputError(f"trace never moves more than {thr:g} from its initial value {y[0]:g}")
    return float(t[moved.argmax()])


def window(t, y, start: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples with start <= t < start + length, time shifted so start is 0; half-open so a
    5 s window at 100 Hz holds 500 samples and its spectrum has bins every 0.2 Hz."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    # The 1e-9 s slack drops a sample that lands on the window end despite float rounding.
    keep = (t >= start) & (t - start < length - 1e-9)
    return t[keep] - start, y[keep]


def resample(t, y, hz: float = RESAMPLE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation onto k / hz, k = 0, 1, ..., time measured from t[0]."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = int(math.floor((t[-1] - t[0]) * hz + 1e-9)) + 1
    grid = np.arange(n) / hz
    return grid, np.interp(t[0] + grid, t, y)


def rmse(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise InputError(f"rmse needs equal shapes, got {a.shape} and {b.shape}")
    return float(np.sqrt(np.mean((a - b) ** 2)))


def pearson_r(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise InputError(f"pearson_r needs equal shapes, got {a.shape} and {b.shape}")
    da, db = a - a.mean(), b - b.mean()
    den = math.sqrt(np.sum(da * da) * np.sum(db * db))
    if den == 0:
        raise InputError("pearson_r of a constant trace is undefined")
    return float(np.sum(da * db) / den)


def overshoot(y, start: float, target: float) -> float:
    """Percent overshoot: (peak beyond target in the step direction - target) / |target - start|
    * 100, 0 if y never passes the target. y is the response after the step was commanded."""
    step = target - start
    if step == 0:
        raise InputError("overshoot needs target != start")
    beyond = np.max((np.asarray(y, dtype=float) - target) * np.sign(step))
    return float(max(beyond, 0.0) / abs(step) * 100.0)


def settling_time(t, y, goal: float, band: float, t_step: float) -> float | None:
    """Seconds after t_step from which |y - goal| <= band holds to the end of the trace: 0.0 if
    no sample at or after t_step is outside the band, None if the last one is (never settled)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    after = t >= t_step
    outside = np.nonzero(after & (np.abs(y - goal) > band))[0]
    if not len(outside):
        return 0.0
    if outside[-1] + 1 >= len(t):
        return None
    return float(t[outside[-1] + 1] - t_step)


def rise_time(t, y, start: float, target: float, t_step: float, low: float = 0.1,
              high: float = 0.9) -> float | None:
    """Seconds from the first sample at or after t_step that has covered `low` of the way from
    start to target to the first that has covered `high` (10-90 % by default), both counted in
    the step's direction; None if y never covers `high`."""
    step = target - start
    if step == 0:
        raise InputError("rise_time needs target != start")
    if not 0 <= low < high <= 1:
        raise InputError(f"rise_time needs 0 <= low < high <= 1, got {low:g}, {high:g}")
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    after = t >= t_step
    covered = (y - start) / step
    at_low = np.nonzero(after & (covered >= low))[0]
    at_high = np.nonzero(after & (covered >= high))[0]
    if not len(at_high):
        return None
    return float(t[at_high[0]] - t[at_low[0]])


def step_command(t, sp) -> tuple[float, int]:
    """When a run commanded its step, from its setpoint column: (the time of the last row before
    the setpoint changes, the index of the first row that shows the new one). A row holds the
    state after the control step that flew its setpoint, so the command went out at the previous
    row's time: the scenario's step time in a lockstep log."""
    sp = np.asarray(sp, dtype=float)
    moved = np.nonzero(sp != sp[0])[0]
    if not len(moved):
        raise InputError("the setpoint never steps")
    k = int(moved[0])
    return float(t[k - 1]), k


# A step run still oscillates when, over its last OSCILLATION_S, it swings (peak-to-peak about
# its trend) by more than OSCILLATION_FRACTION of the step: 0.3 deg of the 15 deg pitch step.
# The factory steps end within 0.01-0.3 % of theirs, the pitch step with kp 200, ki 250, kd 10
# at 6.1 % (a 1 Hz swing inside the 1 deg band).
OSCILLATION_S = 1.0
OSCILLATION_FRACTION = 0.02

# A step record keeps its figures at these decimals, so every output shows the same value: times
# to the ms (the log's rows are 8 ms apart), overshoot to 0.01 %, errors to 1e-6 rad or m.
DECIMALS = {"time": 3, "pct": 2, "si": 6}


def _rounded(v: float | None, kind: str) -> float | None:
    return None if v is None else round(float(v), DECIMALS[kind])


def si_unit(axis: str) -> str:
    """The SI unit of an axis's values in a run log, as a record's keys carry it."""
    return "rad" if axes.get(axis).is_angle else "m"


def end_oscillation(t, y, seconds: float = OSCILLATION_S) -> float:
    """Peak-to-peak of y about its straight-line trend over the last `seconds` of the trace: a
    response still swinging at the end shows it, one still creeping toward its goal does not."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    last = t >= t[-1] - seconds
    if last.sum() < 3:
        raise InputError(f"the trace holds fewer than 3 samples in its last {seconds:g} s")
    tl, yl = t[last] - t[-1], y[last]
    slope, offset = np.polyfit(tl, yl, 1)
    r = yl - (slope * tl + offset)
    return float(r.max() - r.min())


def step_response(t, y, sp, axis: str) -> dict:
    """The figures of a step on `axis` from its state trace y and setpoint trace sp on the
    samples t, SI with the unit in each key, from the step command (step_command) to the end of
    the trace: overshoot, settling time within the axis's band, rise time 10-90 %, final error,
    RMSE to the ideal step (the setpoint), and the oscillation left at the end (end_oscillation)
    with whether it exceeds OSCILLATION_FRACTION of the step (a response swinging inside the band
    still counts as settled by the band alone)."""
    ax, u = axes.get(axis), si_unit(axis)
    t, y, sp = (np.asarray(v, dtype=float) for v in (t, y, sp))
    t_cmd, k = step_command(t, sp)
    start, goal = float(sp[0]), float(sp[-1])
    e = y[k:] - sp[k:]
    swing = _rounded(end_oscillation(t[k:], y[k:]), "si")
    return {"overshoot_pct": _rounded(overshoot(y[k:], start, goal), "pct"),
            "settling_time_s": _rounded(settling_time(t, y, goal, ax.settle_band, t_cmd),
                                        "time"),
            f"settling_band_{u}": ax.settle_band,
            "rise_time_s": _rounded(rise_time(t, y, start, goal, t_cmd), "time"),
            f"final_error_{u}": _rounded(y[-1] - goal, "si"),
            f"rmse_{u}": _rounded(np.sqrt(np.mean(e * e)), "si"),
            f"oscillation_{u}": swing,
            "oscillating": bool(swing > OSCILLATION_FRACTION * abs(goal - start))}


def step_traces(log, axis: str):
    """(t, y, setpoint on t's samples) of the axis in a run log (a CSV path or RunTraces)."""
    a = axes.get(axis)
    t, y = column_trace(log, a.column)
    ts, sp = column_trace(log, a.setpoint_column)
    if len(ts) != len(t) or not np.array_equal(ts, t):
        sp = np.interp(t, ts, sp)
    return t, y, sp


def step_metrics(log, axis: str) -> dict:
    """The step record (step_response) of a run log: what every command prints or stores of a
    step run."""
    traces = step_traces(log, axis)
    try:
        return step_response(*traces, axis)
    except ValueError as e:
        raise InputError(f"{log}: {axis}: {e}") from None


def shown(axis: str, key: str, value) -> str:
    """A step record's value as every text output shows it: angles in deg to 0.001, positions in
    m to 0.1 mm, times to the ms, overshoot to 0.01 %, margins to 0.1 deg or dB; None is "never"
    ("not settled")."""
    if value is None:
        if key.endswith("_deg") or key.endswith("_db"):
            return "none in the trusted band"
        return "not settled" if key == "settling_time_s" else "never"
    if key == "oscillating":
        return "still oscillating" if value else "no"
    if key == "overshoot_pct":
        return f"{value:.2f} %"
    if key.endswith("_s"):
        return f"{value:.3f} s"
    if key.endswith("_deg") or key.endswith("_db"):     # margins (analysis.freq)
        return f"{value:.1f} {'deg' if key.endswith('_deg') else 'dB'}"
    ax = axes.get(axis)
    signed = key.startswith("final_error")         # a value of the axis (z: altitude); the rest
    shown_value = ax.display_value(value) if signed else ax.display(value)   # are magnitudes
    pp = " p-p" if key.startswith("oscillation") else ""
    return f"{shown_value:{'+' if signed else ''}.{3 if ax.is_angle else 4}f} {ax.unit}{pp}"


# The record's figures that have a better direction: all lower-better, the final error by its
# magnitude; None (never settled, never rose) is the worst value.
LOWER_BETTER = ("overshoot_pct", "settling_time_s", "rise_time_s", "final_error", "rmse",
                "oscillation")


def judged(key: str, value: float | None) -> float:
    """A figure as its direction judges it: lower is better, |final error|, None worst."""
    if value is None:
        return math.inf
    return abs(value) if key.startswith("final_error") else value


def change(key: str, before: float | None, after: float | None, tolerance: float = 0.0) -> str:
    """"improved", "regressed" or "ok": whether `after` is better or worse than `before` by
    more than `tolerance`, in the figure's direction (judged)."""
    if before is None and after is None:
        return "ok"
    a, b = judged(key, before), judged(key, after)
    if math.isinf(a) or math.isinf(b):
        return "improved" if math.isinf(a) else "regressed"
    return "regressed" if b - a > tolerance else "improved" if a - b > tolerance else "ok"


def settling_shown(axis: str, record: dict) -> str:
    """A record's settling time as text, never a bare "settled" for a run that still swings:
    "1.104 s, still oscillating 0.878 deg p-p"."""
    text = shown(axis, "settling_time_s", record["settling_time_s"])
    if record["oscillating"]:
        key = f"oscillation_{si_unit(axis)}"
        text += f", still oscillating {shown(axis, key, record[key])}"
    return text


def median_power_frequency(y, hz: float) -> float:
    """Frequency (Hz) splitting the area under the power spectrum into two equal halves.

    One-sided periodogram (scipy.signal.periodogram, rectangular window) of y minus its mean;
    the area is the cumulative sum over frequency bins (resolution hz / len(y)), and the result
    is the first bin where it reaches half the total, so a sinusoid on a bin gives its own
    frequency exactly."""
    from scipy.signal import periodogram
    f, p = periodogram(np.asarray(y, dtype=float), fs=hz, detrend="constant")
    area = np.cumsum(p)
    if area[-1] == 0:
        raise InputError("a constant trace has no median power frequency")
    return float(f[np.searchsorted(area, area[-1] / 2)])


def prepare(t, y, axis: str, step: float | None = None, hz: float = RESAMPLE_HZ,
            commanded_at: float | None = None):
    """The paper's preprocessing: truncate to motion onset, keep WINDOW_S[axis], resample.
    Returns (onset time, resampled t, resampled y)."""
    onset = motion_onset(t, y, step, commanded_at=commanded_at)
    tw, yw = window(t, y, onset, WINDOW_S[check_axis(axis)])
    if len(tw) < 2:
        raise InputError(f"fewer than 2 samples after motion onset at {onset:g} s")
    return (onset, *resample(tw, yw, hz))


@dataclass
class Comparison:
    """Trace A (e.g. simulated) against trace B (e.g. measured), in SI units (rad or m).
    Overshoots (on each trace's samples in its window, at the step record's precision) are
    None when no target was given."""
    axis: str
    onset_a_s: float
    onset_b_s: float
    duration_s: float
    rmse: float
    r: float
    overshoot_a_pct: float | None
    overshoot_b_pct: float | None
    fmed_a_hz: float
    fmed_b_hz: float

    @property
    def unit(self) -> str:
        return "rad" if self.axis in ANGLE_AXES else "m"

    def to_row(self) -> dict:
        return {**asdict(self), "unit": self.unit}


def compare(trace_a, trace_b, axis: str, target: float | None = None,
            hz: float = RESAMPLE_HZ, commanded_at: float | None = None) -> Comparison:
    """Paper pipeline on two (t, y) traces. Each is truncated to its own motion onset (so the
    two need no common time base), windowed to WINDOW_S[axis], resampled to hz, and cut to the
    shorter of the two (duration_s = samples / hz). target is the commanded final value; each
    trace's step runs from its own initial value to it: y[0], or with commanded_at (both traces
    are runs of one schedule, which commanded the step at that time of both) its value at the
    command, from where its onset is searched (motion_onset)."""
    check_axis(axis)
    prepared, peaks = [], []
    for t, y in (trace_a, trace_b):
        y0 = start_value(t, y, commanded_at)
        step = None if target is None else target - y0
        prepared.append(prepare(t, y, axis, step, hz, commanded_at))
        if target is not None:
            # On the logged samples of the window, as the step record takes it
            _, yw = window(t, y, prepared[-1][0], WINDOW_S[axis])
            peaks.append(_rounded(overshoot(yw, y0, target), "pct"))
    (oa, _, ya), (ob, _, yb) = prepared
    n = min(len(ya), len(yb))
    ya, yb = ya[:n], yb[:n]
    oa_pct, ob_pct = peaks or (None, None)
    return Comparison(axis=axis, onset_a_s=oa, onset_b_s=ob, duration_s=n / hz,
                      rmse=rmse(ya, yb), r=pearson_r(ya, yb), overshoot_a_pct=oa_pct,
                      overshoot_b_pct=ob_pct, fmed_a_hz=median_power_frequency(ya, hz),
                      fmed_b_hz=median_power_frequency(yb, hz))


def start_value(t, y, commanded_at: float | None = None) -> float:
    """Where a step starts from: y[0], or the first sample at or after commanded_at."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if commanded_at is None:
        return float(y[0])
    after = np.nonzero(t >= commanded_at)[0]
    if not len(after):
        raise InputError(f"the trace ends at {t[-1]:g} s, before the step command at "
                         f"{commanded_at:g} s")
    return float(y[after[0]])
