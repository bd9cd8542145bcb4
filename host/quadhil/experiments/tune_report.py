"""What a tuning leaves: the result of each stage and of the whole, the before/after figures of
every scenario flown, the bound warnings, and the files (tune.json, history.csv, gains.json, the
start and tuned logs and their overlay plots)."""

from __future__ import annotations

import csv
import json
import math
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

from quadhil.board import gain_file
from quadhil.experiments import robust as rb
from quadhil.analysis.metrics import settling_shown, shown, si_unit, step_metrics
from quadhil.experiments.costs import FAIL_COST
from quadhil.experiments.tune_limits import (constraint_lines, constraint_rows, figure_warnings,
                                             result_line)

EDGE = 0.05                 # a tuned gain this close to a bound, as a share of the log2 range


@dataclass
class StageResult:
    stage: int
    loops: tuple[str, ...]
    axis: str
    params: tuple[str, ...]         # loop.gain, in search order
    flights: list[dict]
    bounds: dict                    # loop.gain -> (low, high) absolute
    start: dict                     # loop -> all five gains
    best: dict
    start_cost: float
    best_cost: float
    evaluations: int                # candidates
    runs: int                       # closed-loop runs: candidates x flights
    kind: str                       # nominal or robust (the worst case over the flights)
    shown: bool                     # its flights are rows of the before/after table
    history: list[dict]
    warnings: list[str]
    first: dict = field(repr=False)         # the start's record, with its logs
    best_record: dict = field(repr=False)

    def to_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k not in ("first", "best_record")}
        d["history"] = [{k: v for k, v in r.items() if k != "logs"} for r in self.history]
        return d


@dataclass
class TuneResult:
    axis: str
    loops: tuple[str, ...]
    strategy: str                   # single, sequential or joint
    method: str
    objective: str                  # itae, rmse or reference
    budget: int                     # candidates per stage
    seed: int
    robust: dict | None             # the variation set and its aggregate
    reference: str | None
    stages: list[StageResult]
    start: dict                     # loop -> gains, the tuned loops
    best: dict
    start_cost: float               # the start and the result on the last stage's scenarios
    best_cost: float
    evaluations: int
    runs: int
    scenarios: list[dict]           # before/after per scenario flown, SI
    warnings: list[str]
    out_dir: Path
    gain_file: Path
    plots: dict                     # scenario -> overlay PNG
    wall_s: float
    executor: str
    constraints: list[dict] = field(default_factory=list)   # a limit per scenario, SI

    @property
    def improved(self) -> bool:
        return self.best_cost < self.start_cost

    @property
    def unmet(self) -> list[dict]:
        """The constraints the tuned gains break."""
        return [c for c in self.constraints if not c["met"]]

    def to_dict(self) -> dict:
        """As tune.json holds it: the files named relative to out_dir."""
        d = {k: v for k, v in asdict(self).items() if k != "stages"}
        d.update(stages=[s.to_dict() for s in self.stages], improved=self.improved,
                 cost_unit=si_unit(self.axis) if self.objective == "reference" else None,
                 gain_units={lp: gain_file.units(lp) for lp in self.loops},
                 out_dir=str(self.out_dir), gain_file=self._rel(self.gain_file),
                 plots={k: self._rel(v) for k, v in self.plots.items()},
                 scenarios=[{**r, "start_log": self._rel(r["start_log"]),
                             "tuned_log": self._rel(r["tuned_log"])} for r in self.scenarios])
        return d

    def _rel(self, path) -> str | None:
        return None if path is None else Path(path).relative_to(self.out_dir).as_posix()


def final_gains(start: dict, stages) -> dict:
    """Every loop's gains after the stages: the start, each stage's best on top."""
    final = {n: dict(g) for n, g in start.items()}
    for st in stages:
        final.update(st.best)
    return final


def stage_result(plan, history: list[dict], kind: str, shown: bool) -> StageResult:
    first = history[0]
    best = min(history, key=lambda r: (r["cost"], r["eval"]))
    best_g = {lp: {**plan.start[lp], **{k: best[f"{lp}.{k}"] for p, k in plan.params
                                        if p == lp}} for lp in plan.loops}
    return StageResult(plan.stage, plan.loops, plan.axis, plan.labels,
                       [f.to_dict() for f in plan.flights], plan.abs_bounds, plan.start, best_g,
                       first["cost"], best["cost"], len(history),
                       len(history) * len(plan.flights), kind, shown, history,
                       bound_warnings(plan, best_g), first, best)


def bound_warnings(plan, best: dict) -> list[str]:
    """A line per tuned gain that ended within EDGE of its bound, measured on the log2 range
    the search runs in (so 5 % is the same factor at either end, whatever the bounds)."""
    out = []
    for (lp, k), lo_x, hi_x in zip(plan.params, plan.lo_x, plan.hi_x):
        v = best[lp][k]
        share = (math.log2(v / plan.defaults[lp][k]) - lo_x) / (hi_x - lo_x)
        if EDGE < share < 1 - EDGE:
            continue
        lo, hi = plan.abs_bounds[f"{lp}.{k}"]
        side, bound = ("lower", lo) if share <= EDGE else ("upper", hi)
        out.append(f"warning: {lp}.{k} = {v:.4g} ended within 5 % of its {side} bound "
                   f"{bound:.4g} (5 % of the log-space search range {lo:.4g}..{hi:.4g}): the "
                   f"best gain may lie beyond it; {_widen(plan, lp, k, side)}")
    return out


def _widen(plan, lp: str, k: str, side: str) -> str:
    """What to do about a gain at its bound: the --bounds that doubles the range on that side,
    within the firmware's limit; at the limit, what else can move."""
    d = plan.defaults[lp][k]
    lo, hi = (b / d for b in plan.abs_bounds[f"{lp}.{k}"])
    top = gain_file.limits(lp)[k][1] / d
    if side == "lower":
        return f"widen it, e.g. --bounds {lp}.{k}={lo / 2:.4g}:{hi:.4g} (factors of {d:g})"
    if hi * (1 + 1e-9) >= top:
        return (f"it is at the firmware's limit {top * d:g} {gain_file.units(lp)[k]}, so no "
                f"bound can widen it: tune other gains (--tune) or another loop (--loops)")
    return (f"widen it, e.g. --bounds {lp}.{k}={lo:.4g}:{min(2 * hi, top):.4g} (factors of "
            f"{d:g})")


def regression_warnings(rows: list[dict]) -> list[str]:
    """A line per scenario the tuned gains fly worse than the start: a stage can cost another
    stage's step (an inner loop tuned on its own step, then the outer step)."""
    return [f"warning: {r['scenario']}: the tuned gains fly it worse than the start (cost "
            f"{r['start']['cost']:.4g} -> {r['tuned']['cost']:.4g})"
            for r in rows if "cost" in r["start"] and "cost" in r["tuned"]
            and r["tuned"]["cost"] > r["start"]["cost"]]


# --- the whole tuning ------------------------------------------------------------------------

def finish(s, stages: list[StageResult], checks: list[dict], described: str,
           wall_s: float, margins: list[dict] | None = None) -> TuneResult:
    """The before/after rows from the check logs, the logs and plots kept, the files written;
    margins: the measured margin constraint rows (tune._margin_rows)."""
    final = final_gains(s.start, stages)
    shown = [(planned, st) for planned, st in zip(s.stages, stages) if planned.shown]
    single = sum(len(planned.flights) for planned, _ in shown) == 1
    rows, plots = [], {}
    for (planned, st), pair in zip(shown, checks):
        for f in planned.flights:
            logs = pair[f.name]
            row = {"scenario": f.name, "stage": st.stage, "axis": f.axis, "about": f.about,
                   "start": _figures(s.judge, logs[0], f.axis),
                   "tuned": _figures(s.judge, logs[1], f.axis)}
            kept = _keep_logs(s.out_dir, f, logs, single)
            png = _plot(s, f, kept, row, single)
            if png:
                plots[f.name] = png
            row.update(start_log=kept[0], tuned_log=kept[1])
            rows.append(row)
    last = [r for r in rows if r["stage"] == stages[-1].stage]
    start_cost = max(r["start"].get("cost", FAIL_COST) for r in last)
    path = gain_file.write(s.out_dir / "gains.json", final,
                           source={"kind": "tune", "axis": s.axis, "loops": list(s.loops),
                                   "strategy": s.strategy, "tune": "tune.json"})
    res = TuneResult(s.axis, s.loops, s.strategy, s.method,
                     s.judge.label, s.budget, s.seed, _robust_doc() if s.robust else None,
                     s.reference, stages, {lp: s.start[lp] for lp in s.loops},
                     {lp: final[lp] for lp in s.loops}, start_cost, stages[-1].best_cost,
                     sum(st.evaluations for st in stages),
                     sum(st.runs for st in stages) + s.report_runs, rows,
                     # a loop tuned again later (robust after nominal) warns from there
                     [w for st in stages if st.shown for w in st.warnings]
                     + regression_warnings(rows) + figure_warnings(rows), s.out_dir, path,
                     plots, wall_s, described,
                     constraint_rows(getattr(s.judge, "constraints", None), rows)
                     + (margins or []))
    _write(res)
    return res


def _robust_doc() -> dict:
    return {"aggregate": rb.AGGREGATE, "variations": [asdict(v) for v in rb.VARIATIONS],
            "described": rb.describe_variations()}


def _figures(judge, log, axis: str) -> dict:
    """A run's step figures (SI, units in the keys) and its cost; a failed run says so."""
    if log is None or not Path(log).exists():
        return {"error": "the run failed"}
    try:
        return {"cost": judge(log, axis)["cost"], **step_metrics(log, axis)}
    except ValueError as e:
        return {"error": f"metrics: {e}"}


def _folder(out: Path, f, single: bool) -> Path:
    """Where a scenario's logs and plot go: OUT itself when there is one, else OUT/SCENARIO."""
    d = out if single else out / f.file_name
    d.mkdir(parents=True, exist_ok=True)
    return d


def _keep_logs(out: Path, f, logs, single: bool) -> tuple:
    names = ("start.csv", "best.csv") if single else ("start.csv", "tuned.csv")
    d = _folder(out, f, single)
    return tuple(_keep(Path(src), d / name, f"{f.name} {which}") if src else None
                 for src, name, which in zip(logs, names, ("start", "tuned")))


def _keep(src: Path, dst: Path, name: str) -> str | None:
    """Copy a log (and its sidecar, renamed `name`) out of the work folder."""
    if not src.exists():
        return None
    shutil.copyfile(src, dst)
    sidecar = src.with_suffix(".json")
    if sidecar.exists():
        meta = json.loads(sidecar.read_text())
        meta["name"] = name
        dst.with_suffix(".json").write_text(json.dumps(meta, indent=2, sort_keys=True,
                                                       default=str) + "\n")
    return str(dst)


def _plot(s, f, kept, row, single: bool) -> str | None:
    """The scenario with the start and the tuned gains (and the recorded trace, if matched
    on); none if it cannot be drawn."""
    if not all(kept):
        return None
    from quadhil.analysis.plot import overlay_plot      # matplotlib: only when plotting
    png = _folder(s.out_dir, f, single) / "tune.png"
    what = "RMSE to trace" if s.reference else "cost"
    labels = [which if row[which].get("cost") is None else
              f"{which} ({what} {_cost(f.axis, row[which]['cost'], bool(s.reference))})"
              for which in ("start", "tuned")]
    try:
        return str(overlay_plot(list(zip(labels, kept)), f.axis, png,
                                reference=s.reference,
                                title=f"{f.name} step: {'+'.join(s.loops)} tuning"))
    except (ValueError, OSError):
        return None


def _write(res: TuneResult) -> None:
    """tune.json (what `quadhil report` reads) and history.csv, one line per candidate."""
    (res.out_dir / "tune.json").write_text(json.dumps({"kind": "tune", **res.to_dict()},
                                                      indent=2, default=str) + "\n")
    seen = list(dict.fromkeys(c for st in res.stages for r in st.history for c in r))
    cols = (["stage"] if len(res.stages) > 1 else []) + ["eval", "iteration"]
    cols += list(dict.fromkeys(p for st in res.stages for p in st.params)) + ["cost"]
    cols += [c for c in seen if c.startswith("cost_")] + [c for c in ("worst",) if c in seen]
    cols += [c for c in seen if c not in cols and c not in ("error", "logs")] + ["error"]
    with open(res.out_dir / "history.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for st in res.stages:
            for rec in st.history:
                rec = {**rec, "stage": st.stage}
                w.writerow(["" if rec.get(c) is None else rec[c] for c in cols])


# --- text, in the user's units ---------------------------------------------------------------

def _cost(axis: str, cost: float, reference: bool) -> str:
    """A cost as shown: a reference's RMSE in the display unit, else the unitless number."""
    return shown(axis, f"rmse_{si_unit(axis)}", cost) if reference else f"{cost:.4f}"


TABLE_NOTE = ("settling: from the step command, within the band; rise: 10-90 % of the step; "
              "RMSE to the ideal step")


def table_rows(rows: list[dict], objective: str) -> tuple[list[str], list[list[str]]]:
    """The before/after table (header, body): a line per scenario and gain set, angles in deg,
    positions in m; settling within the axis's band, rise 10-90 % of the step, both from the
    step command. The cost is the objective's (a reference's RMSE in the display unit)."""
    ref = objective == "reference"
    head = ["scenario", "gains", "RMSE to trace" if ref else "cost", "overshoot", "settling",
            "band", "rise 10-90", "final error", "RMSE to step"]
    body = []
    for r in rows:
        u = si_unit(r["axis"])
        for which in ("start", "tuned"):
            m = r[which]
            name = r["scenario"] if which == "start" else ""
            if "error" in m:
                body.append([name, which, m["error"]] + [""] * 6)
                continue
            body.append([name, which, _cost(r["axis"], m["cost"], ref),
                         shown(r["axis"], "overshoot_pct", m["overshoot_pct"]),
                         settling_shown(r["axis"], m),
                         *(shown(r["axis"], k, m[k]) for k in
                           (f"settling_band_{u}", "rise_time_s", f"final_error_{u}",
                            f"rmse_{u}"))])
    return head, body


def table_lines(rows: list[dict], objective: str) -> list[str]:
    """table_rows as aligned text."""
    head, body = table_rows(rows, objective)
    widths = [max(len(x[i]) for x in [head] + body) for i in range(len(head))]
    return ["  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                      for i, (c, w) in enumerate(zip(x, widths))).rstrip()
            for x in [head, ["-" * w for w in widths]] + body]


def summary_lines(res: TuneResult) -> list[str]:
    """Each stage's cost, the before/after table, the warnings."""
    ref = res.objective == "reference"
    what = "RMSE to the trace" if ref else "cost"
    lines = []
    for st in res.stages:
        runs = "" if st.runs == st.evaluations else f", {st.runs} runs"
        worst = f", worst of {len(st.flights)} variations" if st.kind == "robust" else ""
        lines.append(f"{'+'.join(st.loops)} on the {st.axis} step{worst}: {what} "
                     f"{_cost(st.axis, st.start_cost, ref)} -> "
                     f"{_cost(st.axis, st.best_cost, ref)} ({st.evaluations} candidates{runs})")
    if len({st.loops for st in res.stages}) > 1:
        lines.append(f"the {res.axis} step from the start: {what} "
                     f"{_cost(res.axis, res.start_cost, ref)} -> "
                     f"{_cost(res.axis, res.best_cost, ref)}")
    lines += ["", *table_lines(res.scenarios, res.objective), TABLE_NOTE, *res.warnings]
    lines += constraint_lines(res.constraints)
    return lines + [result_line(res)]
