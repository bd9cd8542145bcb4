"""Automatic gain tuning: scipy.optimize over the gains of one or more loops, each cost evaluation
one closed-loop step run per flight (search.py). Several loops are tuned in sequence or jointly
(cascade.py); a candidate flies the nominal step or a variation set (robust.py); its cost is
against the ideal step or a recorded trace (costs.py). Then the start and the tuned gains fly
every scenario once more for the before/after report and its files (tune_report.py)."""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from quadhil.board import gain_file
from quadhil.board.gains import GAIN_KEYS, default_gains
from quadhil.experiments import cascade, freqresp, robust as rb, tune_report
from quadhil.experiments.costs import (ConstrainedJudge, StepJudge, check_axis, check_objective,
                                       load_reference, step_scenario)
from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.executors import open_batch, run_tasks
from quadhil.experiments.params import parse_param_overrides
from quadhil.experiments.search import TunePlan, f32, fly_search
from quadhil.experiments.tasks import STEP_PERIOD_S, RunTask, task_elf
from quadhil.experiments.tune_limits import (check_constraints, check_margins, margin_probes,
                                             margin_rows)
from quadhil.experiments.tune_report import StageResult, TuneResult, final_gains

# Default bounds as factors of the protocol.toml default gain, searched in log2 space.
TUNE_BOUNDS = {"kp": (0.25, 4.0), "ki": (0.125, 4.0), "kd": (0.25, 4.0),
               "i_limit": (0.5, 2.0), "out_limit": (0.5, 2.0)}
TUNE_KEYS = ("kp", "ki", "kd")
METHODS = ("nelder-mead", "de")



@dataclass(frozen=True)
class _Stage:
    """One search: its loops, its step, the flights of every candidate. A robust tuning of a
    loop is two: the nominal optimum first (kind "nominal", not shown in the before/after
    table), then the worst case over the variations from there, so that its result is never
    worse in the worst case than the nominal optimum."""
    loops: tuple[str, ...]
    axis: str
    flights: tuple
    kind: str = "nominal"           # or "robust"
    shown: bool = True              # its flights get before/after rows
    probes: tuple = ()              # margin probes every candidate flies too (no table rows)


@dataclass
class _Setup:
    """A checked tuning, before anything flies."""
    axis: str
    loops: tuple[str, ...]
    strategy: str
    stages: list[_Stage]
    keys: tuple[str, ...]
    rel_bounds: dict                # (loop, gain) -> (low, high) factors of the default
    defaults: dict
    start: dict                     # every loop's starting gains, as f32
    judge: object
    reference: str | None
    robust: bool
    method: str
    budget: int
    seed: int
    elf: str | None
    dt: float
    board: object
    out_dir: Path
    work_dir: Path

    @property
    def report_runs(self) -> int:
        """The start and the result on each shown stage's flights, but the start of the first
        stage and the result of the last (runs of their searches)."""
        n = len(self.stages)
        return sum(len(st.flights) * ((i > 0) + (i < n - 1))
                   for i, st in enumerate(self.stages) if st.shown)

    @property
    def total_runs(self) -> int:
        return self.budget * sum(len(st.flights) + len(st.probes) for st in self.stages) \
            + self.report_runs


def tune_gains(axis: str, loop: str | None = None, base_gains: dict | None = None,
               start: dict | None = None, keys=TUNE_KEYS, bounds: dict | None = None,
               budget: int = 40, method: str = "nelder-mead", objective: str | None = None,
               overshoot_weight: float | None = None, window: float | None = None,
               size: float | None = None, seed: int = 0, fixed: dict | None = None, elf=None,
               executor=None, runner=None, out_dir=None, progress: bool = True, report=print,
               dt: float = STEP_PERIOD_S, keep_evals: bool = False, disturbances=None,
               board=None, loops=None, strategy: str | None = None, robust: bool = False,
               reference=None, ref_column: str | None = None,
               constraints: dict | None = None, margins: dict | None = None) -> TuneResult:
    """Tune `keys` of `loops` (or the one `loop`; default: the axis's loop) on the paper's step.

    base_gains: every loop's gains as on the target (default protocol.toml); start: overrides
    of the start, {"kp": v} for one loop or {"pitch.kp": v}; bounds: factors of the
    protocol.toml defaults (TUNE_BOUNDS), {"kd": (lo, hi)} for every loop or {"pitch.kd": ...},
    searched in log2 space. Several loops: `strategy` "sequential" (inner loops first, each on
    its own axis's step, --axis the last one's) or "joint" (all on the `axis` step).
    robust: each loop's nominal optimum first, then from there every candidate flies
    robust.VARIATIONS and costs its worst case. reference: a recorded trace of the `axis`
    step; the cost is the RMSE to it (metrics.compare). constraints: step record figure ->
    the largest value the tuned gains may fly on every flight (tune_limits.CONSTRAINED:
    overshoot_pct, settling_time_s, final_error by magnitude, SI); a candidate that breaks one
    costs more (costs.Constraints), and the result says which ones the tuned gains still break.
    margins: tune_limits.MARGINS figure -> the least each tuned loop must keep, on the
    firmware (the frequency response at the loop's measurement, experiments.freqresp): every
    candidate also flies a short probe of the loop, costed by tune_limits.MarginJudge, and the
    start and the tuned gains are measured with the full chirp once the search is done.
    method "nelder-mead" (default): bounded Nelder-Mead from the start, its initial simplex
    one parallel batch - the better use of a small budget; "de": differential_evolution
    (seeded, every generation one parallel batch) - the better use of many workers. At most
    `budget` candidates per stage; the start is always one of them, so no stage ends worse than
    it began. board: the emulated board every run flies (default: factory); the gains are
    written over it."""
    t_start = time.perf_counter()
    wanted = check_margins(margins, loops if loops is not None else (loop,) if loop else
                           (check_axis(axis).loop,), runner)
    s = _plan(axis, loop, loops, strategy, base_gains, start, keys, bounds, budget, method,
              objective, overshoot_weight, window, size, seed, fixed, elf, runner, out_dir, dt,
              keep_evals, disturbances, board, robust, reference, ref_column, constraints,
              wanted)
    try:
        with open_batch(executor, s.total_runs, "tune", progress, report,
                        _header(s)) as (ex, bar):
            stages = _fly_stages(s, ex, runner, bar, report)
            checks = _fly_checks(s, stages, ex, runner, bar)
            described = ex.describe()
        measured = _margin_rows(s, stages, wanted) if wanted else []
        return tune_report.finish(s, stages, checks, described, time.perf_counter() - t_start,
                                  measured)
    finally:
        if not keep_evals:
            shutil.rmtree(s.work_dir, ignore_errors=True)


# --- plan ------------------------------------------------------------------------------------

def check_inputs(axis: str, loop=None, loops=None, strategy=None, start=None, keys=TUNE_KEYS,
                 bounds=None, budget: int = 40, method: str = "nelder-mead", objective=None,
                 overshoot_weight=None, robust: bool = False, reference=None,
                 ref_column=None, constraints: dict | None = None) -> dict:
    """Every check that needs neither the target's gains nor a run, so that a caller can make
    them before it asks the target: the loops and their stages, the gains, the budget, the
    --start values against the firmware's range, the bounds, the recorded trace."""
    ax = check_axis(axis)
    if method not in METHODS:
        raise ExperimentError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    judge = _judge(objective, overshoot_weight, robust, reference)
    if loop is not None and loops is not None:
        raise ExperimentError("give the loop or the loops, not both")
    tuned = cascade.check_loops(loops if loops is not None else (loop or ax.loop,))
    strategy, stage_axes = cascade.stages(tuned, axis, strategy, one_trace=reference is not None)
    keys = _check_keys(keys)
    if budget < 2:
        raise ExperimentError(f"--budget must be >= 2 runs, got {budget}")
    overrides = _start_overrides(tuned, start)
    rel = parse_bounds(bounds, tuned, keys)
    defaults = default_gains()
    for lp in tuned:        # the --start values now; the target's once it has been read
        given = {k: overrides[(lp, k)] for k in keys if (lp, k) in overrides}
        _check_start(lp, given, given, rel, defaults[lp])
    if reference is not None:
        judge = load_reference(reference, axis, ref_column)
    limits = check_constraints(constraints, ax.name)
    if limits:
        judge = ConstrainedJudge(judge, limits)
    return {"loops": tuned, "strategy": strategy, "stage_axes": stage_axes, "keys": keys,
            "overrides": overrides, "rel": rel, "judge": judge}


def _plan(axis, loop, loops, strategy, base_gains, start, keys, bounds, budget, method,
          objective, overshoot_weight, window, size, seed, fixed, elf, runner, out_dir, dt,
          keep_evals, disturbances, board, robust, reference, ref_column,
          constraints, wanted) -> _Setup:
    """Every input checked before anything flies or is written."""
    c = check_inputs(axis, loop, loops, strategy, start, keys, bounds, budget, method,
                     objective, overshoot_weight, robust, reference, ref_column, constraints)
    tuned, keys, rel = c["loops"], c["keys"], c["rel"]
    defaults = default_gains()
    start_g = _start(defaults, base_gains, c["overrides"])
    for lp in tuned:
        _check_start(lp, keys, start_g[lp], rel, defaults[lp])
    fixed = parse_param_overrides(fixed or {})
    elf = task_elf(elf, runner)
    stages = []
    for lps, a in c["stage_axes"]:
        own = a == axis                     # --size and --window are the --axis step's
        sc = step_scenario(a, size if own else None, window if own else None, seed,
                           disturbances=disturbances)
        probes = margin_probes(lps, wanted, fixed)
        stages.append(_Stage(lps, a, rb.flights(a, sc, fixed, False), shown=not robust,
                             probes=probes))
        if robust:
            stages.append(_Stage(lps, a, rb.flights(a, sc, fixed, True), "robust",
                                 probes=probes))
    out_dir = Path(out_dir or Path("runs") / f"tune-{'-'.join(tuned)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    work = (out_dir / "evals").resolve() if keep_evals \
        else Path(tempfile.mkdtemp(prefix="quadhil-tune-"))
    return _Setup(axis, tuned, c["strategy"], stages, keys, rel, defaults, start_g, c["judge"],
                  None if reference is None else str(reference), robust, method, budget, seed,
                  elf, dt, board, out_dir, work)


def _margin_rows(s: _Setup, stages, wanted: dict) -> list[dict]:
    """The tuned loops' margins, start and tuned (their probe runs in OUT/freq-LOOP-WHICH)."""
    def fly(lp: str, which: str, gains: dict):
        return freqresp.fly(freqresp.plan(lp), s.elf, s.board, s.out_dir / f"freq-{lp}-{which}",
                            gains=travelling(gains, s.defaults, s.loops), setpoint=False,
                            plot=which == "tuned").figures
    return margin_rows(s.loops, s.start, final_gains(s.start, stages), wanted, fly)


def _judge(objective, overshoot_weight, robust, reference):
    if reference is None:
        return StepJudge(check_objective(objective or "itae"),
                         1.0 if overshoot_weight is None else _weight(overshoot_weight))
    if robust:
        raise ExperimentError("--robust and --reference exclude each other: a recorded trace "
                              "is matched on the one plant that recorded it, not over "
                              "variations of it")
    if objective is not None or overshoot_weight is not None:
        raise ExperimentError("--reference: the cost is the RMSE to the recorded trace and "
                              "nothing else; drop --objective and --overshoot-weight")
    return None                     # loaded once the other inputs are checked


def _weight(w: float) -> float:
    if not w >= 0:
        raise ExperimentError("--overshoot-weight must be >= 0")
    return w


def _check_keys(keys) -> tuple[str, ...]:
    keys = tuple(keys)
    bad = [k for k in keys if k not in GAIN_KEYS]
    if bad or not keys or len(set(keys)) != len(keys):
        raise ExperimentError(f"gains to tune: {', '.join(keys) or 'none'}; choose distinct "
                              f"names among {', '.join(GAIN_KEYS)}")
    return keys


def _names(items: dict | None):
    """(loop or None, gain, value) of {"kp": v} / {"pitch.kp": v} items."""
    for name, value in (items or {}).items():
        lp, dot, k = name.rpartition(".")
        yield (lp if dot else None), k, value


def _start_overrides(loops, start) -> dict:
    """(loop, gain) -> value of the --start items, each in the range the firmware accepts."""
    out = {}
    for lp, k, v in _names(start):
        if lp is None:
            if len(loops) > 1:
                raise ExperimentError(f"--start {k}: {len(loops)} loops are tuned; name the "
                                      f"loop, e.g. {loops[0]}.{k}")
            lp = loops[0]
        try:
            out[(lp, k)] = gain_file.check_gain(lp, k, v)
        except gain_file.GainFileError as e:
            raise ExperimentError(f"--start {e}") from None
    return out


def _start(defaults, base_gains, overrides) -> dict:
    """Every loop's start as f32: the base gains with the --start overrides."""
    g = {n: dict(v) for n, v in defaults.items()}
    for n, v in (base_gains or {}).items():
        g.setdefault(n, {}).update(v)
    for (lp, k), v in overrides.items():
        g[lp][k] = v
    return {n: {k: f32(x) for k, x in v.items()} for n, v in g.items()}


def parse_bounds(items: dict[str, tuple[float, float]] | None, loops, keys) -> dict:
    """(loop, gain) -> (low, high) factors of the default: TUNE_BOUNDS (its high end at most
    the firmware's limit), then {"kd": ...} for every tuned loop, then {"pitch.kd": ...} for
    one."""
    defaults = default_gains()
    # the default range stops at the firmware's limit (pitch kp 900 x 4 would pass its 3000)
    b = {(lp, k): (TUNE_BOUNDS[k][0],
                   min(TUNE_BOUNDS[k][1], gain_file.limits(lp)[k][1] / defaults[lp][k]))
         for lp in loops for k in keys}
    named = sorted(_names(items), key=lambda x: x[0] is not None)
    for lp, k, (lo, hi) in named:
        where = f"{lp}.{k}" if lp else k
        if k not in keys or (lp is not None and lp not in loops):
            raise ExperimentError(f"--bounds {where}: not a tuned gain (tuned: "
                                  f"{', '.join(keys)} of {', '.join(loops)})")
        if not (0 < lo < hi) or not math.isfinite(hi):
            raise ExperimentError(f"--bounds {where}={lo:g}:{hi:g}: need 0 < low < high "
                                  "(factors of the default gain)")
        for one in ([lp] if lp else loops):
            b[(one, k)] = (lo, hi)
    for (lp, k), (_, hi) in b.items():
        top, high = gain_file.limits(lp)[k][1], defaults[lp][k] * hi
        if high > top:
            raise ExperimentError(f"--bounds {lp}.{k}: the high bound {high:.6g} is above the "
                                  f"firmware's limit {top:g} {gain_file.units(lp)[k]}")
    return b


def _check_start(loop: str, keys, start: dict, rel: dict, defaults: dict) -> None:
    for k in keys:
        lo, hi = defaults[k] * rel[(loop, k)][0], defaults[k] * rel[(loop, k)][1]
        if not lo * (1 - 1e-6) <= start[k] <= hi * (1 + 1e-6):
            raise ExperimentError(f"start {loop}.{k} = {start[k]:.6g} is outside its bounds "
                                  f"[{lo:.6g}, {hi:.6g}] ({rel[(loop, k)][0]:g}x to "
                                  f"{rel[(loop, k)][1]:g}x the default {defaults[k]:g}); "
                                  "widen them with --bounds")


def _header(s: _Setup) -> str:
    per = f"{s.budget} runs" if not s.robust else \
        f"{s.budget} runs nominal, then {s.budget} candidates x {len(rb.VARIATIONS)} runs " \
        "for the worst case over the variation set"
    what = f" to match {s.reference}" if s.reference else ""
    if len(s.stages) == 1 or s.robust and len(s.stages) == 2:
        st = s.stages[0]
        return (f"tuning {'+'.join(st.loops)} ({', '.join(s.keys)}) on the {st.axis} step{what} "
                f"with {s.method}, budget {per}")
    seq = ", then ".join(dict.fromkeys(f"{'+'.join(st.loops)} on the {st.axis} step"
                                       for st in s.stages))
    return f"tuning ({', '.join(s.keys)}) {seq}, with {s.method}, budget {per} per loop"


# --- fly -------------------------------------------------------------------------------------

def travelling(gains: dict, defaults: dict, always=()) -> dict:
    """The loops whose gains go with a run: those that differ from the firmware defaults, and
    `always`."""
    return {n: g for n, g in gains.items()
            if n in always or any(f32(g[k]) != f32(defaults[n][k]) for k in GAIN_KEYS)}


def _fly_stages(s: _Setup, ex, runner, bar, report) -> list[StageResult]:
    """Each stage from the gains the previous one left."""
    current = {n: dict(g) for n, g in s.start.items()}
    out = []
    many = len(s.stages) > 1
    for i, st in enumerate(s.stages, 1):
        lps, axis, flights = st.loops, st.axis, st.flights
        if many:
            bar.clear()
            kind = f", worst of {len(flights)} variations" if st.kind == "robust" else ""
            report(f"stage {i}/{len(s.stages)}: {'+'.join(lps)} on the {axis} step{kind}")
        others = {n: g for n, g in current.items() if n not in lps}
        plan = TunePlan(i, lps, tuple((lp, k) for lp in lps for k in s.keys), s.method,
                        s.budget, s.seed, s.defaults, {lp: dict(current[lp]) for lp in lps},
                        {p: v for p, v in s.rel_bounds.items() if p[0] in lps},
                        travelling(others, s.defaults), flights + st.probes, s.judge, s.elf,
                        s.dt,
                        s.work_dir / f"stage-{i}" if many else s.work_dir, s.board,
                        f"{'+'.join(lps)}{' robust' if st.kind == 'robust' else ''}: "
                        if many else "")
        history = fly_search(plan, ex, runner, bar, report)
        stage = tune_report.stage_result(plan, history, st.kind, st.shown)
        current.update(stage.best)
        out.append(stage)
    return out


def _fly_checks(s: _Setup, stages: list[StageResult], ex, runner, bar) -> list[dict]:
    """Per shown stage, {flight: (start log, tuned log)}: the start of the first stage and the
    result of the last are runs of their searches; the rest fly now, as one batch."""
    final = final_gains(s.start, stages)
    tasks, checks = [], []
    for i, (planned, st) in enumerate(zip(s.stages, stages)):
        if not planned.shown:
            continue
        pair = {}
        for f in planned.flights:
            logs = []
            for which, gains, flown in (("start", s.start, st.first if i == 0 else None),
                                        ("tuned", final,
                                         st.best_record if i == len(stages) - 1 else None)):
                if flown is not None:
                    logs.append(flown["logs"][f.name])
                    continue
                name = f"{which}-{f.file_name}"
                log = str(s.work_dir / "checks" / f"{name}.csv")
                tasks.append(RunTask(name=name, scenario=f.scenario, log_path=log, elf=s.elf,
                                     plant_params=dict(f.plant), dt=s.dt, board=s.board,
                                     gains=travelling(gains, s.defaults, s.loops),
                                     meta={"kind": "tune-check", "flight": f.name,
                                           "gains": which}))
                logs.append(log)
            pair[f.name] = tuple(logs)
        checks.append(pair)
    failed = {t.log_path for t, o in zip(tasks, run_tasks(ex, tasks, runner, bar)) if not o.ok}
    return [{f: tuple(None if log in failed else log for log in logs)
             for f, logs in pair.items()} for pair in checks]
