"""What a tuning is held to and says of itself: the constraints on the --axis step and the
margins of the tuned loops (checked, searched on, then measured start -> tuned), the figures
that got worse, and the one result line."""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadhil import protocol
from quadhil.analysis.metrics import change, judged, settling_shown, shown, si_unit
from quadhil.experiments import freqresp
from quadhil.experiments.costs import CONSTRAINT_SLOPE, CONSTRAINT_STEP, Constraints
from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.robust import Flight

# The figures a tuning may be constrained on, and the option that sets each
CONSTRAINED = {"overshoot_pct": "--max-overshoot", "settling_time_s": "--max-settling",
               "final_error": "--max-final-error"}
# The margins a tuning may require of each tuned loop (measured by experiments.freqresp on the
# tuned gains, and on the start's for comparison), and the option that sets each
MARGINS = {"phase_margin_deg": "--min-phase-margin", "gain_margin_db": "--min-gain-margin"}


def _limits(given: dict | None, options: dict, what: str) -> dict:
    """figure -> limit of the given ones that are set: known figures, each a number > 0."""
    out = {}
    for k, v in (given or {}).items():
        if k not in options:
            raise ExperimentError(f"unknown {what} {k!r}; use one of {', '.join(options)}")
        if v is None:
            continue
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ExperimentError(f"{options[k]} must be a number > 0, got {v!r}")
        out[k] = float(v)
    return out


def check_constraints(constraints: dict | None, axis: str) -> Constraints:
    """The constraints as costs.Constraints on the axis's step."""
    return Constraints(tuple(_limits(constraints, CONSTRAINED, "constraint").items()), axis)


def check_margins(margins: dict | None, loops, runner) -> dict:
    """The margin limits, for loops that have a step axis, on the firmware."""
    wanted = _limits(margins, MARGINS, "margin")
    if wanted:
        if runner is not None:
            raise ExperimentError(f"{', '.join(MARGINS[k] for k in wanted)}: margins are "
                                  "measured on the firmware, not on a model of the loop")
        bad = [lp for lp in loops if lp not in freqresp.LOOP_AXIS]
        if bad:
            raise ExperimentError(f"{', '.join(MARGINS[k] for k in wanted)}: no step axis "
                                  f"measures the loop {', '.join(bad)}")
    return wanted


# Every candidate of a tuning with margin limits also flies its loop's probe, shorter than
# `quadhil freq`'s: 40 s from 0.5 Hz reads the factory pitch loop's phase margin within 0.1 deg
# and its gain margin within 0.4 dB of the 120 s chirp, in 0.8 s instead of 2.9 s.
SEARCH_PROBE = {"duration": 40.0, "f0": 0.5}


@dataclass(frozen=True)
class MarginJudge:
    """A margin probe's cost: 0 while every limit is met, else CONSTRAINT_STEP plus
    CONSTRAINT_SLOPE times each shortfall as a share of its limit (a margin not measured in
    the trusted band counts as a whole limit short), so that the worst-of-flights cost a
    candidate takes is its step's when the margins hold."""
    plan: freqresp.Plan
    limits: tuple[tuple[str, float], ...]

    label = "margins"

    def columns(self, axis: str) -> tuple[str, ...]:
        return tuple(k for k, _ in self.limits)

    def __call__(self, log, axis: str) -> dict:
        figs, _ = freqresp.analyse(self.plan, None, log, 1.0 / protocol.load().step_period_s)
        out = {k: getattr(figs, k) for k, _ in self.limits}
        cost = 0.0
        for k, limit in self.limits:
            v = out[k]
            if v is None or v < limit:
                short = 1.0 if v is None else (limit - v) / limit
                cost += CONSTRAINT_STEP + CONSTRAINT_SLOPE * short
        out["cost"] = cost
        return out


def margin_probes(loops, wanted: dict, fixed: dict) -> tuple:
    """The probe flights (robust.Flight with a MarginJudge) of the tuned loops that have a step
    axis, when margins are wanted."""
    if not wanted:
        return ()
    out = []
    for lp in loops:
        if lp not in freqresp.LOOP_AXIS:
            continue
        plan = freqresp.plan(lp, **SEARCH_PROBE)
        out.append(Flight(f"{plan.axis}:margins", plan.axis, freqresp.probe_scenario(plan),
                          dict(fixed), f"the {lp} loop's margins (a {plan.duration:g} s probe)",
                          MarginJudge(plan, tuple(wanted.items()))))
    return tuple(out)


def margin_rows(loops, start: dict, final: dict, wanted: dict, fly) -> list[dict]:
    """Each tuned loop's margins with the start's and the tuned gains (fly(loop, "start" or
    "tuned", gains) -> analysis.freq.Figures), against the limits: constraint rows of kind
    "min"."""
    rows = []
    for lp in loops:
        got = {which: fly(lp, which, g) for which, g in (("start", start), ("tuned", final))}
        for k, limit in wanted.items():
            a, b = getattr(got["start"], k), getattr(got["tuned"], k)
            rows.append({"scenario": f"{lp} loop", "axis": freqresp.LOOP_AXIS[lp], "figure": k,
                         "kind": "min", "limit": limit, "start": a, "tuned": b,
                         "met": b is not None and b >= limit})
    return rows


# The record's figures compared before and after, and what the warnings call them
COMPARED = {"overshoot_pct": "overshoot", "settling_time_s": "settling time",
            "rise_time_s": "rise time", "final_error": "final error",
            "rmse": "RMSE to the step", "oscillation": "swing at the end"}


def _keyed(key: str, axis: str) -> str:
    return f"{key}_{si_unit(axis)}" if key in ("final_error", "rmse", "oscillation") else key


def figure_warnings(rows: list[dict]) -> list[str]:
    """A line per figure of a scenario that the tuned gains fly worse than the start (in its
    direction: metrics.change), and per scenario they leave oscillating: a lower cost never
    hides a figure that got worse."""
    out = []
    for r in rows:
        a, b, axis = r["start"], r["tuned"], r["axis"]
        if "error" in a or "error" in b:
            continue
        for key, name in COMPARED.items():
            k = _keyed(key, axis)
            if change(k, a[k], b[k]) == "regressed":
                out.append(f"warning: {r['scenario']}: the {name} got worse with the tuned "
                           f"gains: {shown(axis, k, a[k])} -> {shown(axis, k, b[k])}")
        if b["oscillating"] and not a["oscillating"]:
            out.append(f"warning: {r['scenario']}: the tuned gains leave it oscillating "
                       f"({settling_shown(axis, b)})")
    return out


def constraint_rows(constraints, rows: list[dict]) -> list[dict]:
    """Each constraint on each scenario: its limit, the start's and the tuned value, met."""
    out = []
    for r in rows:
        for k, limit in constraints.keyed(r["axis"]) if constraints else ():
            a, b = r["start"].get(k), r["tuned"].get(k)
            met = "error" not in r["tuned"] and judged(k, b) <= limit
            out.append({"scenario": r["scenario"], "axis": r["axis"], "figure": k,
                        "kind": "max", "limit": limit, "start": a, "tuned": b, "met": met})
    return out


def constraint_lines(constraints: list[dict]) -> list[str]:
    return [f"constraint {c['scenario']}: "
            f"{_magnitude(c['figure'])} {'>=' if c['kind'] == 'min' else '<='} "
            f"{shown(c['axis'], c['figure'], c['limit']).lstrip('+')}: start "
            f"{shown(c['axis'], c['figure'], c['start'])} -> tuned "
            f"{shown(c['axis'], c['figure'], c['tuned'])}, {'met' if c['met'] else 'NOT MET'}"
            for c in constraints]


def _magnitude(key: str) -> str:
    return f"|{key}|" if key.startswith("final_error") else key


def result_line(res) -> str:
    """The tuning's outcome in one line: never a bare success while a constraint is broken or a
    figure got worse."""
    if res.unmet:
        return (f"result: NOT MET: the tuned gains break {len(res.unmet)} of "
                f"{len(res.constraints)} constraints; loosen them, widen --bounds or raise "
                "--budget")
    worse = [w for w in res.warnings if " got worse " in w or "leave it oscillating" in w
             or "worse than the start" in w]
    if not res.improved:
        return "result: no better gains found: the start is kept"
    met = "every constraint met" if res.constraints else f"{res.objective} cost lower"
    if worse:
        n = len(worse)
        return f"result: {met}, but {n} figure{'s' * (n > 1)} got worse (the warnings above)"
    return f"result: {met}, no figure got worse"
