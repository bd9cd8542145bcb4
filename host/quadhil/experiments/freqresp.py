"""The frequency-response experiment of one loop in the emulated closed loop: a chirp on the
loop's setpoint (the closed-loop response and its bandwidth) and a chirp on the measurement the
board is sent (the loop gain: margins and sensitivity), each flown on the paper's rig for the
loop's axis and analysed by analysis.freq."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from quadhil import axes, protocol
from quadhil.analysis.freq import LOOP_PHASE_LOW
from quadhil.analysis.traces import column_trace, load_trace
from quadhil.experiments.errors import ExperimentError
from quadhil.scenario import Probe, Scenario, Setpoint, TAIL_S

# The axis whose step exercises each loop (alt: z, pos_x: x, ...)
LOOP_AXIS = {a.loop: name for name, a in axes.AXES.items()}
LEAD_S = 1.0                # hover before the chirp
LOOP_CURVE = "loop gain L"
# Defaults per kind of loop: attitude loops cross over at a few Hz, position loops well below
# 1 Hz. (f0, f1 in Hz, chirp s, Welch segment s, amplitude in the display unit.) The probe's
# rate grows with frequency: 0.25 deg at 31 Hz is 0.85 rad/s, 94 us through a kd of 110, inside
# the 250 us output limit (1 deg saturated such a loop and read its margins off a clipped one).
DEFAULTS = {"deg": (0.2, 31.0, 120.0, 8.0, 0.25), "m": (0.05, 5.0, 240.0, 32.0, 0.05)}


@dataclass(frozen=True)
class Plan:
    loop: str
    axis: str
    amplitude: float        # SI (rad or m)
    f0: float
    f1: float
    duration: float
    segment_s: float

    def to_dict(self) -> dict:
        return asdict(self)


def plan(loop: str, amplitude: float | None = None, f0: float | None = None,
         f1: float | None = None, duration: float | None = None) -> Plan:
    """The checked experiment for `loop`; amplitude in the axis's display unit (deg or m)."""
    if loop not in LOOP_AXIS:
        raise ExperimentError(f"unknown loop {loop!r}; loops with a step axis: "
                              f"{', '.join(LOOP_AXIS)}")
    axis = axes.get(LOOP_AXIS[loop])
    d_f0, d_f1, d_dur, seg, d_amp = DEFAULTS[axis.unit]
    f0, f1 = f0 or d_f0, f1 or d_f1
    nyquist = 0.5 / protocol.load().step_period_s
    if not 0 < f0 < f1 <= nyquist / 2:
        raise ExperimentError(f"the chirp needs 0 < f0 < f1 <= {nyquist / 2:g} Hz (a quarter of "
                              f"the HIL rate), got {f0:g}..{f1:g}")
    duration = duration or d_dur
    if duration * f0 < 8:
        raise ExperimentError(f"a {duration:g} s chirp from {f0:g} Hz is too short to resolve "
                              f"its low end: give --duration >= {8 / f0:g} s or a higher --f0")
    seg = min(seg, duration / 4)
    amp = axis.from_display(d_amp if amplitude is None else amplitude)
    if not (math.isfinite(amp) and amp > 0):
        raise ExperimentError(f"--amplitude must be > 0, got {amplitude!r}")
    return Plan(loop, axis.name, amp, f0, f1, duration, seg)


def _hold(axis: str) -> Setpoint:
    return Setpoint(mode=axes.get(axis).mode)


def probe_scenario(p: Plan) -> Scenario:
    """A hover on the axis's rig with the chirp on the board's measurement of the axis."""
    a = axes.get(p.axis)
    return Scenario(name=f"freq-{p.loop}-probe", duration=LEAD_S + p.duration + TAIL_S,
                    schedule=((0.0, _hold(p.axis)),), free_dof=a.rig,
                    probe=Probe(p.axis, p.amplitude, p.f0, p.f1, LEAD_S, p.duration))


def setpoint_scenario(p: Plan, dt: float) -> Scenario:
    """The same chirp as the loop's setpoint, a new setpoint every step (z: up is -z)."""
    a = axes.get(p.axis)
    chirp = Probe(p.axis, p.amplitude, p.f0, p.f1, LEAD_S, p.duration)
    t = LEAD_S + np.arange(round(p.duration / dt) + 1) * dt
    values, _ = chirp.value(t)
    hold = _hold(p.axis)
    schedule = ((0.0, hold),) + tuple((float(ti), replace(hold, **{p.axis: float(v)}))
                                      for ti, v in zip(t, values)) + \
        ((LEAD_S + p.duration + dt, hold),)
    return Scenario(name=f"freq-{p.loop}-setpoint", duration=LEAD_S + p.duration + TAIL_S,
                    schedule=schedule, free_dof=a.rig)


def _window(t, p: Plan):
    return (t >= LEAD_S) & (t <= LEAD_S + p.duration)


def analyse(p: Plan, setpoint_log: Path | None, probe_log: Path, hz: float):
    """(Figures, {name: Response}) of the two runs (setpoint_log None: no bandwidth); the probe
    run's log may be the RunTraces of its axis column a worker read."""
    from quadhil.analysis import freq
    a = axes.get(p.axis)
    t, y = column_trace(probe_log, a.column)
    # A row holds the state after its step; the board was sent the previous row's state with
    # the probe at that row's time: row i's state went out at t[i] with probe.value(t[i]).
    n, _ = probe_scenario(p).probe.value(t)
    keep = _window(t, p)
    loop, sens, comp = freq.probe_responses(t[keep], y[keep], n[keep], hz, p.segment_s)
    curves = {LOOP_CURVE: loop, "sensitivity S": sens}
    closed = None
    if setpoint_log is not None:
        ts, ys = load_trace(setpoint_log, value_col=a.column)
        _, r = load_trace(setpoint_log, value_col=a.setpoint_column)
        keep = _window(ts, p)
        closed = freq.estimate(r[keep], ys[keep], hz, p.segment_s)
        curves = {"setpoint to state T_r": closed, **curves}
    return freq.figures(p.loop, closed, loop, sens), curves


@dataclass
class FreqResult:
    plan: Plan
    figures: object             # analysis.freq.Figures
    curves: dict                # name -> analysis.freq.Response
    logs: dict                  # "setpoint" / "probe" -> Path
    json_path: Path
    png: Path | None


def fly(p: Plan, elf, board, out: Path, gains: dict | None = None, setpoint: bool = True,
        plot: bool = True) -> FreqResult:
    """Both runs (or only the probe), analysed; freq.json and bode.png in `out`."""
    from quadhil.loop.lockstep import LockstepRun
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dt = protocol.load().step_period_s
    logs = {}
    runs = [("probe", probe_scenario(p))]
    if setpoint:
        runs.insert(0, ("setpoint", setpoint_scenario(p, dt)))
    for name, sc in runs:
        logs[name] = LockstepRun(elf, sc, out / f"{sc.name}.csv", board=board,
                                 gains=gains).run().log
    figs, curves = analyse(p, logs.get("setpoint"), logs["probe"], 1.0 / dt)
    png = None
    if plot:
        from quadhil.analysis.freq import bode_plot
        png = bode_plot(out / "bode.png", f"{p.loop} loop ({p.axis} on its rig)", curves, figs,
                        {LOOP_CURVE: LOOP_PHASE_LOW})
    from quadhil.analysis.freq import response_dict
    doc = {"plan": p.to_dict(), "figures": figs.to_dict(),
           "responses": {k: response_dict(v, LOOP_PHASE_LOW if k == LOOP_CURVE else -180.0)
                         for k, v in curves.items()},
           "logs": {k: str(v) for k, v in logs.items()},
           "gains_source": board.describe() if board is not None else {"kind": "factory"},
           "plot": str(png) if png else None}
    path = out / "freq.json"
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return FreqResult(p, figs, curves, logs, path, png)
