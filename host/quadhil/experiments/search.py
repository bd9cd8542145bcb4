"""The search of a gain tuning: the closed-loop cost of a gain set (each distinct set, as the
wire's f32, flown once, in batches on the executor) and the optimizers that drive it, in log2 of
gain / default within the bounds."""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadhil.board.gains import GAIN_KEYS
from quadhil.board.image import BoardImage
from quadhil.experiments.costs import FAIL_COST, step_cost
from quadhil.experiments.executors import open_batch, run_tasks
from quadhil.experiments.tasks import RunTask
from quadhil.scenario import Scenario


def f32(v: float) -> float:
    """What a gain becomes on the wire (QH_SET_GAINS carries f32)."""
    return float(np.float32(v))


@dataclass
class TunePlan:
    """A checked tuning: what flies (scenario, plant, gains of the other loops) and the search
    (keys of `loop`, in log2 of gain / default, within rel_bounds)."""
    axis: str
    loop: str
    keys: tuple[str, ...]
    method: str
    objective: str
    overshoot_weight: float
    budget: int
    seed: int
    defaults: dict                  # the loop's protocol.toml gains: the search's unit
    start: dict                     # all five gains of the loop, as f32
    rel_bounds: dict                # tuned gain -> (low, high) factors of the default
    base_gains: dict                # the other loops' gains, where they differ from defaults
    fixed: dict
    elf: str | None
    scenario: Scenario
    dt: float
    out_dir: Path
    work_dir: Path                  # the evaluations' logs
    keep_evals: bool
    board: BoardImage | None        # the emulated board every evaluation flies

    @property
    def abs_bounds(self) -> dict:
        return {k: (self.defaults[k] * lo, self.defaults[k] * hi)
                for k, (lo, hi) in self.rel_bounds.items()}

    @property
    def lo_x(self) -> np.ndarray:
        return np.array([math.log2(self.rel_bounds[k][0]) for k in self.keys])

    @property
    def hi_x(self) -> np.ndarray:
        return np.array([math.log2(self.rel_bounds[k][1]) for k in self.keys])


class _Tuner:
    """Maps a point x (log2 of gain / default, per tuned key) to a closed-loop cost; every
    distinct f32 gain set is flown once. prefetch() flies a batch on the executor; cost() reads
    the cache, so the optimizer's own calls are cheap and happen in a deterministic order."""

    def __init__(self, plan: TunePlan, executor, runner, progress, report) -> None:
        self.plan = plan
        self.executor, self.runner = executor, runner
        self.progress = progress
        self.report = report
        self.cache: dict[tuple, dict] = {}
        self.history: list[dict] = []
        self.iteration = 0

    def gains_of(self, x) -> dict[str, float]:
        g = dict(self.plan.start)
        for k, xi in zip(self.plan.keys, x):
            g[k] = f32(self.plan.defaults[k] * 2.0 ** float(xi))
        return g

    def x_of(self, gains) -> np.ndarray:
        return np.array([math.log2(gains[k] / self.plan.defaults[k]) for k in self.plan.keys])

    @staticmethod
    def key(gains) -> tuple:
        return tuple(gains[k] for k in GAIN_KEYS)

    def prefetch(self, xs) -> None:
        """Fly the points not flown yet, as one batch, within the budget."""
        todo, keys = [], set()
        for x in xs:
            g = self.gains_of(x)
            k = self.key(g)
            if k in self.cache or k in keys:
                continue
            if len(self.history) + len(todo) >= self.plan.budget:
                break
            keys.add(k)
            todo.append(g)
        if not todo:
            return
        tasks = [self._task(g, len(self.history) + i) for i, g in enumerate(todo, 1)]
        loop, tuned = self.plan.loop, self.plan.keys
        outcomes = run_tasks(self.executor, tasks, self.runner, self.progress,
                             describe=lambda t: " ".join(
                                 f"{k}={t.gains[loop][k]:.4g}" for k in tuned))
        for task, g, out in zip(tasks, todo, outcomes):
            rec = self._record(task, g, out)
            self.cache[self.key(g)] = rec
            self.history.append(rec)

    def _task(self, g: dict, n: int) -> RunTask:
        p = self.plan
        return RunTask(name=f"eval-{n:04d}", scenario=p.scenario,
                       log_path=str(p.work_dir / f"eval-{n:04d}.csv"), elf=p.elf,
                       plant_params=dict(p.fixed), gains={**p.base_gains, p.loop: g}, dt=p.dt,
                       board=p.board,
                       meta={"kind": "tune-eval", "eval": n, "axis": p.axis, "loop": p.loop,
                             "gains": g})

    def _record(self, task: RunTask, g: dict, out) -> dict:
        """The history line of one evaluation; a failed run or trace costs FAIL_COST."""
        p = self.plan
        rec = {"eval": task.meta["eval"], "iteration": self.iteration,
               **{k: g[k] for k in p.keys}, "cost": FAIL_COST, "itae": None, "rmse": None,
               "overshoot_pct": None, "error": out.error, "log": task.log_path}
        if out.ok:
            try:
                rec.update(step_cost(task.log_path, p.axis, p.objective, p.overshoot_weight))
            except ValueError as e:
                rec["error"] = f"metrics: {e}"
        return rec

    def cost(self, x) -> float:
        g = self.gains_of(x)
        k = self.key(g)
        if k not in self.cache:
            self.prefetch([x])
        rec = self.cache.get(k)
        return FAIL_COST if rec is None else rec["cost"]     # None: budget exhausted

    def map(self, func, xs):
        """The `workers` map of differential_evolution: fly the batch in parallel, then let
        scipy's wrapper call the (cached) objective in order."""
        xs = [np.asarray(x) for x in xs]
        self.prefetch(xs)
        out = [func(x) for x in xs]
        self.end_iteration()
        return out

    def best(self) -> dict:
        return min(self.history, key=lambda r: (r["cost"], r["eval"]))

    def end_iteration(self) -> None:
        """Report the best so far; later evaluations belong to the next iteration."""
        if self.history:
            b = self.best()
            gains = "  ".join(f"{k}={b[k]:.4g}" for k in self.plan.keys)
            if self.progress:
                self.progress.clear()
            self.report(f"iter {self.iteration:3d}  evals {len(self.history):3d}/"
                        f"{self.plan.budget}  best cost {b['cost']:.4f}  {gains}")
        self.iteration += 1


def fly_search(plan: TunePlan, executor, runner, progress, report) -> tuple[list[dict], str]:
    """Run the optimizer, every cost a closed-loop run: (the evaluations in order, the
    executor's description)."""
    header = (f"tuning {plan.loop} ({', '.join(plan.keys)}) on the {plan.axis} step with "
              f"{plan.method}, budget {plan.budget} runs")
    with open_batch(executor, plan.budget, f"tune {plan.loop}", progress, report,
                    header) as (ex, bar):
        tuner = _Tuner(plan, ex, runner, bar, report)
        x0 = np.clip(tuner.x_of(plan.start), plan.lo_x, plan.hi_x)
        search = _differential_evolution if plan.method == "de" else _nelder_mead
        search(tuner, plan, x0)
        if not tuner.history:
            tuner.prefetch([x0])
        return tuner.history, ex.describe()


def _differential_evolution(tuner: _Tuner, plan: TunePlan, x0) -> None:
    """Seeded, deferred updating: each generation is one parallel batch (tuner.map); the start
    is a member of the first."""
    from scipy import optimize          # heavy: only a tuning needs it
    pop = max(5, min(5 * len(plan.keys), plan.budget // 4))
    gens = max(0, plan.budget // pop - 1)
    init = np.vstack([x0, _latin_hypercube(pop - 1, plan.lo_x, plan.hi_x, plan.seed)])
    optimize.differential_evolution(
        tuner.cost, list(zip(plan.lo_x, plan.hi_x)), init=init, maxiter=gens, polish=False,
        updating="deferred", workers=tuner.map, tol=1e-3,
        **_seed_kw(optimize.differential_evolution, plan.seed))


def _nelder_mead(tuner: _Tuner, plan: TunePlan, x0) -> None:
    """Bounded Nelder-Mead from the start, half an octave per gain for the initial simplex."""
    from scipy import optimize          # heavy: only a tuning needs it
    lo_x, hi_x = plan.lo_x, plan.hi_x
    simplex = [x0]
    for i in range(len(plan.keys)):
        x = x0.copy()
        x[i] = x[i] + 0.5 if x[i] + 0.5 <= hi_x[i] else x[i] - 0.5
        simplex.append(x)
    # The initial simplex is known up front: fly it as one parallel batch.
    tuner.prefetch(simplex)
    optimize.minimize(tuner.cost, x0, method="Nelder-Mead", bounds=list(zip(lo_x, hi_x)),
                      callback=lambda *_: tuner.end_iteration(),
                      options={"maxfev": plan.budget, "initial_simplex": np.array(simplex),
                               "xatol": 0.01, "fatol": 1e-4})


def _latin_hypercube(n: int, lo, hi, seed: int) -> np.ndarray:
    if n <= 0:
        return np.empty((0, len(lo)))
    from scipy.stats import qmc         # heavy: only differential evolution needs it
    return qmc.scale(qmc.LatinHypercube(d=len(lo), **_seed_kw(qmc.LatinHypercube, seed))
                     .random(n), lo, hi)


def _seed_kw(fn, seed: int) -> dict:
    """scipy >= 1.15 calls the seed `rng`; older versions `seed`."""
    return {"rng": seed} if "rng" in inspect.signature(fn).parameters else {"seed": seed}
