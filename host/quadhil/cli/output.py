"""What the commands print: the progress line, a run's summary, gain tables, name-value lists."""

from __future__ import annotations

import json
import sys
import time

from quadhil import axes
from quadhil.board import gain_file
from quadhil.board.gains import GAIN_KEYS


def progress_printer(label: str):
    """A one-line progress indicator on stderr (only when it is a terminal)."""
    tty = sys.stderr.isatty()
    t0 = time.monotonic()

    def show(k: int, n: int) -> None:
        if not tty:
            return
        pct = 100.0 * k / max(n, 1)
        sys.stderr.write(f"\r{label}: {pct:5.1f}%  {time.monotonic() - t0:6.1f} s")
        if k >= n:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return show


def say(quiet: bool):
    """print, flushed (progress lines of a long command), or nothing when quiet."""
    return (lambda line: None) if quiet else (lambda line: print(line, flush=True))


def warn(message: str) -> None:
    print(f"quadhil: warning: {message}", file=sys.stderr)


def format_pairs(values: dict, width: int = 18) -> str:
    return "\n".join(f"{k:{width}s} {v}" for k, v in values.items())


def emit(values: dict, as_json: bool, width: int = 18) -> None:
    print(json.dumps(values, indent=2) if as_json else format_pairs(values, width))


def print_gains(gains: dict, show_units: bool = False) -> None:
    """One row per loop: kp, ki, kd, i_limit, out_limit; with show_units, each loop's units
    under its row. A loop label may carry a suffix ("pitch was")."""
    print(f"{'loop':10s} " + " ".join(f"{k:>11s}" for k in GAIN_KEYS))
    for name, g in gains.items():
        print(f"{name:10s} " + " ".join(f"{g[k]:11.6g}" for k in GAIN_KEYS))
        if show_units:
            u = gain_file.units(name.split()[0])
            print(f"{'':10s} " + " ".join(f"{u[k]:>11s}" for k in GAIN_KEYS))


def comparison_lines(row: dict, indent: str = "") -> list[str]:
    """A metrics.Comparison row as text: RMSE also in the axis's display unit."""
    axis = axes.get(row["axis"])
    lines = []
    for k, v in row.items():
        if k == "rmse":
            v = f"{v:.6g} {row['unit']} ({axis.display(v):.4g} {axis.unit})"
        lines.append(f"{indent}{k:18s} {v}")
    return lines


def step_lines(s: dict) -> list[str]:
    """A step record (run.step_metrics) as text, each value as metrics.shown gives it."""
    from quadhil.analysis.metrics import OSCILLATION_S, settling_shown, shown
    name, u = s["axis"], s["unit"]
    axis = axes.get(name)

    def show(key: str) -> str:
        return shown(name, key, s[key])
    return [f"step:           {axis.label} to {axis.display_value(s['target']):.3f} {axis.unit}",
            f"final error:    {show(f'final_error_{u}')}",
            f"overshoot:      {show('overshoot_pct')}",
            f"settling time:  {settling_shown(name, s)} (band +-{show(f'settling_band_{u}')})",
            f"rise 10-90 %:   {show('rise_time_s')}",
            f"rmse to step:   {show(f'rmse_{u}')}",
            f"last {OSCILLATION_S:g} s swing: {show(f'oscillation_{u}')}"
            + (" (still oscillating)" if s["oscillating"] else ""),
            f"paper's bound:  {paper_bound(s)}"]


def paper_bound(s: dict) -> str:
    """The step record against axes.PAPER_OVERSHOOT_PCT: overshoot, settled within the paper's
    window, no swing left; "met" or which part is not."""
    name = s["axis"]
    limit, window = axes.PAPER_OVERSHOOT_PCT[name], axes.get(name).window_s
    broken = [what for what, bad in (
        ("overshoot", s["overshoot_pct"] > limit),
        ("settling", s["settling_time_s"] is None or s["settling_time_s"] > window),
        ("swing", s["oscillating"])) if bad]
    verdict = "met" if not broken else f"NOT MET ({', '.join(broken)})"
    return (f"overshoot <= {limit:.2f} % ({axes.PAPER_SOURCE[name]}), settled within "
            f"{window:g} s, not oscillating: {verdict}")


def format_summary(s: dict) -> str:
    """The text form of a run's summary (run.summarize, hil.summarize), values in display units."""
    lines = [f"log:            {s['log']}"]
    if "source" in s:
        lines.append(f"source:         {s['source']}")
    if "plot" in s:
        lines.append(f"plot:           {s['plot']}")
    if "axis" in s:
        lines += step_lines(s)
    if "vs_reference" in s:
        lines += ["vs reference:"] + comparison_lines(s["vs_reference"], "  ")
    if "sim_s" in s:
        share = ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["wall_share"].items())
        lines += [f"emulated:       {s['sim_s']:.2f} s in {s['wall_s']:.2f} s wall "
                  f"= {s['realtime_factor']:.1f}x real time ({share})",
                  f"uart0:          {s['uart0']['in']} B in, {s['uart0']['out']} B out, "
                  f"{s['uart0']['dropped']} dropped"]
    if "jitter_us" in s:
        j = s["jitter_us"]
        lines += [f"steps:          {s['steps']} at {s['rate_hz']:g} Hz, {s['overruns']} overruns",
                  f"jitter:         mean {j['mean']:.0f} us, p99 {j['p99']:.0f} us, "
                  f"max {j['max']:.0f} us"]
    return "\n".join(lines)
