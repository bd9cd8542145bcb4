"""The search of a gain tuning: the closed-loop cost of a gain set (each distinct set, as the
wire's f32, flown once on every flight of the stage, in batches on the executor) and the
optimizers that drive it, in log2 of gain / default within the bounds."""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadhil.board.gains import GAIN_KEYS
from quadhil.board.image import BoardImage
from quadhil.experiments.costs import FAIL_COST, step_columns
from quadhil.experiments.executors import run_tasks
from quadhil.experiments.robust import Flight
from quadhil.experiments.tasks import RunTask


def f32(v: float) -> float:
    """What a gain becomes on the wire (QH_SET_GAINS carries f32)."""
    return float(np.float32(v))


@dataclass
class TunePlan:
    """One search, a stage of a tuning: the tuned (loop, gain) pairs in log2 of gain / default
    within rel_bounds; every candidate flies each flight with the other loops' gains."""
    stage: int                      # 1-based
    loops: tuple[str, ...]
    params: tuple[tuple[str, str], ...]     # (loop, gain), in search order
    method: str
    budget: int                     # candidates (gain sets) at most
    seed: int
    defaults: dict                  # loop -> protocol.toml gains: the search's unit
    start: dict                     # loop -> all five gains of each tuned loop, as f32
    rel_bounds: dict                # (loop, gain) -> (low, high) factors of the default
    context: dict                   # the other loops' gains that travel with each run
    flights: tuple[Flight, ...]
    judge: object                   # costs.StepJudge or costs.ReferenceJudge
    elf: str | None
    dt: float
    work_dir: Path                  # the evaluations' logs
    board: BoardImage | None        # the emulated board every evaluation flies
    prefix: str = ""                # of the progress lines, naming the stage when there are more

    @property
    def name(self) -> str:
        return "+".join(self.loops)

    @property
    def axis(self) -> str:
        return self.flights[0].axis

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(f"{loop}.{k}" for loop, k in self.params)

    @property
    def abs_bounds(self) -> dict:
        return {f"{loop}.{k}": (self.defaults[loop][k] * lo, self.defaults[loop][k] * hi)
                for (loop, k), (lo, hi) in self.rel_bounds.items()}

    @property
    def lo_x(self) -> np.ndarray:
        return np.array([math.log2(self.rel_bounds[p][0]) for p in self.params])

    @property
    def hi_x(self) -> np.ndarray:
        return np.array([math.log2(self.rel_bounds[p][1]) for p in self.params])

    def show(self, label: str) -> str:
        """A gain's name in progress lines: kp for a one-loop stage, pitch.kp otherwise."""
        return label.partition(".")[2] if len(self.loops) == 1 else label


class _Tuner:
    """Maps a point x (log2 of gain / default, per tuned pair) to a closed-loop cost; every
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
        self.x0 = np.clip(self.x_of(plan.start), plan.lo_x, plan.hi_x)

    def gains_of(self, x) -> dict[str, dict[str, float]]:
        g = {loop: dict(v) for loop, v in self.plan.start.items()}
        if np.allclose(x, self.x0, rtol=0.0, atol=1e-12):
            return g        # the start as given, not its log2 round trip (and scipy's scaling)
        for (loop, k), xi in zip(self.plan.params, x):
            g[loop][k] = f32(self.plan.defaults[loop][k] * 2.0 ** float(xi))
        return g

    def x_of(self, gains) -> np.ndarray:
        return np.array([math.log2(gains[loop][k] / self.plan.defaults[loop][k])
                         for loop, k in self.plan.params])

    @staticmethod
    def key(gains) -> tuple:
        return tuple(g[k] for g in gains.values() for k in GAIN_KEYS)

    def prefetch(self, xs) -> None:
        """Fly the points not flown yet, each on every flight, as one batch, within the
        budget."""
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
        p = self.plan
        numbered = [(len(self.history) + i, g) for i, g in enumerate(todo, 1)]
        tasks = [self._task(g, n, f) for n, g in numbered for f in p.flights]
        outcomes = run_tasks(self.executor, tasks, self.runner, self.progress,
                             describe=self._describe)
        per = len(p.flights)
        for i, (n, g) in enumerate(numbered):
            rec = self._record(n, g, tasks[i * per:(i + 1) * per],
                               outcomes[i * per:(i + 1) * per])
            self.cache[self.key(g)] = rec
            self.history.append(rec)

    def _describe(self, task: RunTask) -> str:
        p = self.plan
        gains = " ".join(f"{p.show(f'{loop}.{k}')}={task.gains[loop][k]:.4g}"
                         for loop, k in p.params)
        return gains if len(p.flights) == 1 else f"{gains} [{task.meta['flight']}]"

    def _task(self, g: dict, n: int, flight: Flight) -> RunTask:
        p = self.plan
        name = f"eval-{n:04d}" if len(p.flights) == 1 else f"eval-{n:04d}-{flight.file_name}"
        return RunTask(name=name, scenario=flight.scenario,
                       log_path=str(p.work_dir / f"{name}.csv"), elf=p.elf,
                       plant_params=dict(flight.plant), gains={**p.context, **g}, dt=p.dt,
                       board=p.board, traces=step_columns(flight.axis),
                       meta={"kind": "tune-eval", "eval": n, "stage": p.stage, "axis": p.axis,
                             "loops": list(p.loops), "flight": flight.name, "gains": g})

    def _record(self, n: int, g: dict, tasks, outcomes) -> dict:
        """The history line of one candidate: its cost is the worst over the flights
        (robust.AGGREGATE), with that flight's figures; a failed run or trace costs
        FAIL_COST."""
        p = self.plan
        many = len(p.flights) > 1
        columns = p.judge.columns(p.axis)
        rec = {"eval": n, "iteration": self.iteration,
               **{f"{loop}.{k}": g[loop][k] for loop, k in p.params}}
        per, errors = {}, []
        for flight, out in zip(p.flights, outcomes):
            where = f"{flight.name}: " if many else ""
            per[flight.name] = {"cost": FAIL_COST}
            if not out.ok:
                errors.append(where + out.error)
                continue
            try:
                per[flight.name] = (flight.judge or p.judge)(out.log_or_traces(), flight.axis)
            except ValueError as e:
                errors.append(f"{where}metrics: {e}")
        worst = max(per, key=lambda name: per[name]["cost"])
        rec["cost"] = per[worst]["cost"]
        if many:
            rec.update({f"cost_{name}": c["cost"] for name, c in per.items()}, worst=worst)
        rec.update({c: per[worst].get(c) for c in columns})
        rec.update({c: per[f.name].get(c) for f in p.flights if f.judge
                    for c in f.judge.columns(f.axis)})
        rec["error"] = "; ".join(errors) or None
        rec["logs"] = {f.name: t.log_path for f, t in zip(p.flights, tasks)}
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
            b, p = self.best(), self.plan
            gains = "  ".join(f"{p.show(label)}={b[label]:.4g}" for label in p.labels)
            if self.progress:
                self.progress.clear()
            self.report(f"{p.prefix}iter {self.iteration:3d}  evals {len(self.history):3d}/"
                        f"{p.budget}  best cost {b['cost']:.4f}  {gains}")
        self.iteration += 1


def fly_search(plan: TunePlan, executor, runner, progress, report) -> list[dict]:
    """Run the optimizer on an opened executor, every cost a closed-loop run per flight: the
    candidates in order, the start first, each with its logs."""
    tuner = _Tuner(plan, executor, runner, progress, report)
    search = _differential_evolution if plan.method == "de" else _nelder_mead
    search(tuner, plan, tuner.x0)
    if not tuner.history:
        tuner.prefetch([tuner.x0])
    return tuner.history


def _differential_evolution(tuner: _Tuner, plan: TunePlan, x0) -> None:
    """Seeded, deferred updating: each generation is one parallel batch (tuner.map); the start
    is a member of the first."""
    from scipy import optimize          # heavy: only a tuning needs it
    pop = max(5, min(5 * len(plan.params), plan.budget // 4))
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
    for i in range(len(plan.params)):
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
