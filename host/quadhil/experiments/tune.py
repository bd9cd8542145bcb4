"""Automatic gain tuning: scipy.optimize over one loop's gains on the paper's step for an axis,
each cost evaluation a closed-loop step run (the search itself is in search.py); the result and
its files (tune.json, history.csv, start.csv, best.csv, tune.png)."""

from __future__ import annotations

import csv
import json
import math
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from quadhil.board.gains import GAIN_KEYS, default_gains
from quadhil.experiments.costs import check_axis, check_objective, step_scenario
from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.params import parse_param_overrides
from quadhil.experiments.search import TunePlan, f32, fly_search
from quadhil.experiments.tasks import STEP_PERIOD_S, task_elf

# Default bounds as factors of the protocol.toml default gain, searched in log2 space.
TUNE_BOUNDS = {"kp": (0.25, 4.0), "ki": (0.125, 4.0), "kd": (0.25, 4.0),
               "i_limit": (0.5, 2.0), "out_limit": (0.5, 2.0)}
TUNE_KEYS = ("kp", "ki", "kd")
METHODS = ("nelder-mead", "de")
HISTORY_COLUMNS = ["eval", "iteration", "cost", "itae", "rmse", "overshoot_pct", "error"]


def parse_bounds(items: dict[str, tuple[float, float]] | None, keys) -> dict:
    b = {k: TUNE_BOUNDS[k] for k in keys}
    for k, (lo, hi) in (items or {}).items():
        if k not in keys:
            raise ExperimentError(f"--bounds {k}: not a tuned gain (tuned: {', '.join(keys)})")
        if not (0 < lo < hi) or not math.isfinite(hi):
            raise ExperimentError(f"--bounds {k}={lo:g}:{hi:g}: need 0 < low < high (factors "
                                  "of the default gain)")
        b[k] = (lo, hi)
    return b


@dataclass
class TuneResult:
    axis: str
    loop: str
    keys: tuple[str, ...]
    method: str
    objective: str
    budget: int
    seed: int
    bounds: dict                    # gain -> (low, high) absolute
    start: dict                     # all five gains of the loop
    best: dict
    start_cost: float
    best_cost: float
    evaluations: int
    history: list[dict]
    out_dir: Path
    start_log: Path | None
    best_log: Path | None
    plot_path: Path | None
    wall_s: float
    executor: str

    @property
    def improved(self) -> bool:
        return self.best_cost < self.start_cost

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("out_dir", "start_log", "best_log", "plot_path"):
            d[k] = str(d[k]) if d[k] is not None else None
        d["keys"] = list(self.keys)
        d["improved"] = self.improved
        return d


def tune_gains(axis: str, loop: str | None = None, base_gains: dict | None = None,
               start: dict | None = None, keys=TUNE_KEYS, bounds: dict | None = None,
               budget: int = 40, method: str = "nelder-mead", objective: str = "itae",
               overshoot_weight: float = 1.0, window: float | None = None,
               size: float | None = None, seed: int = 0, fixed: dict | None = None, elf=None,
               executor=None, runner=None, out_dir=None, progress: bool = True, report=print,
               dt: float = STEP_PERIOD_S, keep_evals: bool = False,
               disturbances=None, board=None) -> TuneResult:
    """Tune `keys` of `loop` (default: the axis's loop) on the paper's step for `axis`.

    base_gains: the gains of every loop as on the target (default protocol.toml); start: the
    loop's starting gains (default base_gains[loop]). Bounds are factors of the protocol.toml
    defaults (TUNE_BOUNDS, overridable per gain), searched in log2 space. method
    "nelder-mead" (default): bounded Nelder-Mead from the start, its initial simplex flown as one
    parallel batch, then one run at a time - the better use of a small budget; "de":
    differential_evolution (seeded, deferred updating, every generation flown in parallel) -
    the better use of many workers. At most `budget` closed-loop runs; the start is always one
    of them, so the result is never worse than it. board: the emulated board every run flies
    (default: factory); base_gains are written over it."""
    t_start = time.perf_counter()
    plan = _plan_tune(axis, loop, base_gains, start, keys, bounds, budget, method, objective,
                      overshoot_weight, window, size, seed, fixed, elf, runner, out_dir, dt,
                      keep_evals, disturbances, board)
    history, described = fly_search(plan, executor, runner, progress, report)
    result = _evaluate_tune(plan, history, described, t_start)
    _write_tune_files(result)
    return result


# --- plan ------------------------------------------------------------------------------------

def _plan_tune(axis, loop, base_gains, start, keys, bounds, budget, method, objective,
               overshoot_weight, window, size, seed, fixed, elf, runner, out_dir, dt,
               keep_evals, disturbances, board) -> TunePlan:
    """Every input checked before anything flies."""
    ax = check_axis(axis)
    if method not in METHODS:
        raise ExperimentError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    check_objective(objective)
    defaults = default_gains()
    loop = loop or ax.loop
    if loop not in defaults:
        raise ExperimentError(f"unknown loop {loop!r}; loops are {', '.join(defaults)}")
    keys = _check_keys(keys)
    if budget < 2:
        raise ExperimentError(f"--budget must be >= 2 runs, got {budget}")
    if overshoot_weight < 0:
        raise ExperimentError("--overshoot-weight must be >= 0")
    start_g, rel, others = _gains(loop, keys, base_gains, start, bounds, defaults)
    fixed = parse_param_overrides(fixed or {})
    elf = task_elf(elf, runner)
    scenario = step_scenario(axis, size, window, seed, tail=0.0, disturbances=disturbances)
    out_dir = Path(out_dir or Path("runs") / f"tune-{loop}")
    out_dir.mkdir(parents=True, exist_ok=True)
    work = (out_dir / "evals").resolve() if keep_evals \
        else Path(tempfile.mkdtemp(prefix="quadhil-tune-"))
    return TunePlan(axis, loop, keys, method, objective, overshoot_weight, budget, seed,
                    defaults[loop], start_g, rel, others, fixed, elf, scenario, dt, out_dir,
                    work, keep_evals, board)


def _gains(loop, keys, base_gains, start, bounds, defaults) -> tuple[dict, dict, dict]:
    """(the loop's start as f32, the bounds as factors of the default, the other loops' gains
    where they differ from the firmware defaults: only those travel with each run)."""
    base = {n: dict(g) for n, g in (base_gains or defaults).items()}
    start_g = {k: f32(v) for k, v in {**defaults[loop], **base.get(loop, {}),
                                      **(start or {})}.items()}
    rel = parse_bounds(bounds, keys)
    _check_start(loop, keys, start_g, rel, defaults[loop])
    others = {n: g for n, g in base.items()
              if n != loop and any(f32(g[k]) != f32(defaults[n][k]) for k in GAIN_KEYS)}
    return start_g, rel, others


def _check_keys(keys) -> tuple[str, ...]:
    keys = tuple(keys)
    bad = [k for k in keys if k not in GAIN_KEYS]
    if bad or not keys or len(set(keys)) != len(keys):
        raise ExperimentError(f"gains to tune: {', '.join(keys) or 'none'}; choose distinct "
                              f"names among {', '.join(GAIN_KEYS)}")
    return keys


def _check_start(loop: str, keys, start: dict, rel: dict, defaults: dict) -> None:
    for k in keys:
        lo, hi = defaults[k] * rel[k][0], defaults[k] * rel[k][1]
        if not lo * (1 - 1e-6) <= start[k] <= hi * (1 + 1e-6):
            raise ExperimentError(f"start {loop}.{k} = {start[k]:.6g} is outside its bounds "
                                  f"[{lo:.6g}, {hi:.6g}] ({rel[k][0]:g}x to {rel[k][1]:g}x the "
                                  f"default {defaults[k]:g}); widen them with --bounds")


# --- evaluate and write ----------------------------------------------------------------------

def _evaluate_tune(plan: TunePlan, history: list[dict], described: str,
                   t_start: float) -> TuneResult:
    """The start (always the first run) and the best run: their logs kept as start.csv and
    best.csv, plotted together as tune.png; the evaluations' logs dropped unless kept."""
    first = history[0]
    best = min(history, key=lambda r: (r["cost"], r["eval"]))
    start_log = _keep(Path(first["log"]), plan.out_dir / "start.csv", f"{plan.loop} start")
    best_log = _keep(Path(best["log"]), plan.out_dir / "best.csv", f"{plan.loop} tuned")
    if not plan.keep_evals:
        shutil.rmtree(plan.work_dir, ignore_errors=True)
    best_g = {**plan.start, **{k: best[k] for k in plan.keys}}
    plot_path = _plot_tune(plan, first, best, start_log, best_log)
    for rec in history:
        rec["log"] = None
    return TuneResult(plan.axis, plan.loop, plan.keys, plan.method, plan.objective, plan.budget,
                      plan.seed, plan.abs_bounds, plan.start, best_g, first["cost"],
                      best["cost"], len(history), history, plan.out_dir, start_log, best_log,
                      plot_path, time.perf_counter() - t_start, described)


def _keep(src: Path, dst: Path, name: str) -> Path | None:
    """Copy an evaluation's log (and sidecar, renamed `name`) out of the work folder."""
    if not src.exists():
        return None
    shutil.copyfile(src, dst)
    sidecar = src.with_suffix(".json")
    if sidecar.exists():
        meta = json.loads(sidecar.read_text())
        meta["name"] = name
        dst.with_suffix(".json").write_text(json.dumps(meta, indent=2, sort_keys=True,
                                                       default=str) + "\n")
    return dst


def _plot_tune(plan: TunePlan, first, best, start_log, best_log) -> Path | None:
    """tune.png: the step with the start and the tuned gains; none if it cannot be drawn."""
    if not (start_log and best_log):
        return None
    from quadhil.analysis.plot import overlay_plot      # matplotlib: only when plotting
    try:
        return overlay_plot([(f"start (cost {first['cost']:.3f})", start_log),
                             (f"tuned (cost {best['cost']:.3f})", best_log)], plan.axis,
                            plan.out_dir / "tune.png",
                            title=f"{plan.axis} step: {plan.loop} tuning")
    except (ValueError, OSError):
        return None


def _write_tune_files(res: TuneResult) -> None:
    """tune.json (what `quadhil report` reads) and history.csv, one line per evaluation."""
    (res.out_dir / "tune.json").write_text(json.dumps({"kind": "tune", **res.to_dict()},
                                                      indent=2, default=str) + "\n")
    cols = [*HISTORY_COLUMNS[:2], *res.keys, *HISTORY_COLUMNS[2:]]
    with open(res.out_dir / "history.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for rec in res.history:
            w.writerow(["" if rec.get(c) is None else rec[c] for c in cols])
