"""Experiments on the emulated closed loop (DESIGN.md, "Experiment protocol and metrics"):

- parameter sweeps: one closed-loop step run per value of a plant parameter, compared with a
  measured trace or with the run at the parameter's default value, tabulated like the paper's
  Tables 2-5 (trial, coefficient, RMSE, R, O, f_med);
- automatic gain tuning: scipy.optimize over one loop's gains, each cost evaluation a closed-loop
  step run;
- the runs themselves, serially, on a local process pool or on a Dask distributed cluster, with
  identical results: every run is a deterministic lockstep run whose inputs are all in its
  RunTask, and every metric is computed afterwards, in the calling process, from the CSV logs.

A "runner" is a top-level (picklable) function runner(task, log_path) -> dict that writes the
run's CSV log (and JSON sidecar) at log_path; the default, lockstep_runner, flies the firmware ELF
under the emulator. Tests inject a model of the loop instead."""

from __future__ import annotations

import csv
import functools
import inspect
import json
import math
import multiprocessing
import os
import shutil
import socket
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from quadhil import axes, protocol
from quadhil.board.gains import default_gains
from quadhil.vehicle.plant import PARAM_PATHS
from quadhil.loop.runlog import AXIS_COLUMNS
from quadhil.scenario import Scenario

GAIN_KEYS = protocol.load().gain_keys
ANGLE_AXES = axes.ANGLE_AXES
# The paper pairs each drag coefficient with the step that exposes it (Tables 2-5); inertias and
# mass follow the same axes.
PARAM_AXIS = {"kx": "x", "ky": "y", "kz": "z", "cx": "roll", "cy": "pitch", "cz": "yaw",
              "ixx": "roll", "iyy": "pitch", "izz": "yaw", "mass": "z"}
# The loop a step on each axis exercises most directly (protocol.toml [[loop]] names).
AXIS_LOOP = {n: a.loop for n, a in axes.AXES.items()}
# Each run flies this long past the metric window so the window after motion onset is complete.
TAIL_S = 1.0
# Tuning: default bounds as factors of the protocol.toml default gain, searched in log2 space.
TUNE_BOUNDS = {"kp": (0.25, 4.0), "ki": (0.125, 4.0), "kd": (0.25, 4.0),
               "i_limit": (0.5, 2.0), "out_limit": (0.5, 2.0)}
TUNE_KEYS = ("kp", "ki", "kd")
FAIL_COST = 1000.0          # cost of a run that failed or whose trace is not finite
OBJECTIVES = ("itae", "rmse")
METHODS = ("nelder-mead", "de")


class ExperimentError(Exception):
    """A user error (bad parameter, value, file) or an unreachable executor; the message says
    which item is at fault."""


# --- parameters and sweep specifications ------------------------------------------------------

def plant_defaults() -> dict[str, float]:
    """The dynamics core's default value of every PARAM_PATHS parameter."""
    from quadhil import _dynamics
    body = _dynamics.PlantParams().body
    out = {}
    for name, (attr, i) in PARAM_PATHS.items():
        v = getattr(body, attr)
        out[name] = float(v if i is None else np.asarray(v)[i])
    return out


def check_param_name(name: str, what: str = "parameter") -> str:
    if name not in PARAM_PATHS:
        raise ExperimentError(f"unknown plant {what} {name!r}; valid names: "
                              f"{', '.join(PARAM_PATHS)}")
    return name


def check_value(name: str, value: float, where: str) -> None:
    """Physical range of a plant parameter: drag >= 0, mass and inertias > 0."""
    if not math.isfinite(value):
        raise ExperimentError(f"{where}: {value!r} is not a finite number")
    if name.startswith(("k", "c")) and value < 0:
        raise ExperimentError(f"{where}: drag coefficient {name} must be >= 0, got {value:g}")
    if name in ("mass", "ixx", "iyy", "izz") and value <= 0:
        raise ExperimentError(f"{where}: {name} must be > 0, got {value:g}")


@dataclass(frozen=True)
class SweepSpec:
    """names: one parameter, or several tied to the same value (kx+ky: the paper applied kx to
    both x and y); values in the order given."""
    names: tuple[str, ...]
    values: tuple[float, ...]
    texts: tuple[str, ...]          # the values as typed, for messages

    @property
    def label(self) -> str:
        return "+".join(self.names)

    def overrides(self, value: float) -> dict[str, float]:
        return {n: value for n in self.names}


def parse_sweep_spec(text: str) -> SweepSpec:
    """'kx=0.65,1,1.25' or 'kx+ky=0.65,1'. Errors name the parameter and the item."""
    name_part, sep, values_part = text.partition("=")
    if not sep or not name_part.strip():
        raise ExperimentError(f"sweep: expected NAME=V1,V2,... (e.g. kx=0.65,1,1.25), "
                              f"got {text!r}")
    names = tuple(n.strip() for n in name_part.split("+"))
    for n in names:
        if not n:
            raise ExperimentError(f"sweep: empty parameter name in {name_part!r}")
        check_param_name(n)
    if len(set(names)) != len(names):
        raise ExperimentError(f"sweep: parameter named twice in {name_part!r}")
    label = "+".join(names)
    items = values_part.split(",")
    if not values_part.strip():
        raise ExperimentError(f"sweep {label}: no values after '='")
    values, texts, seen = [], [], {}
    for i, item in enumerate(items, 1):
        where = f"sweep {label}: item {i} of {len(items)}"
        s = item.strip()
        if not s:
            raise ExperimentError(f"{where} is empty")
        try:
            v = float(s)
        except ValueError:
            raise ExperimentError(f"{where}, {s!r}, is not a number") from None
        for n in names:
            check_value(n, v, f"{where}, {s!r}")
        if v in seen:
            raise ExperimentError(f"sweep {label}: value {s} appears twice (items {seen[v]} "
                                  f"and {i})")
        seen[v] = i
        values.append(v)
        texts.append(s)
    return SweepSpec(names, tuple(values), tuple(texts))


def parse_param_overrides(pairs: dict[str, float], what: str = "--param") -> dict[str, float]:
    out = {}
    for name, value in pairs.items():
        check_param_name(name)
        check_value(name, float(value), f"{what} {name}")
        out[name] = float(value)
    return out


def fmt_value(v: float) -> str:
    return format(v, "g")


# --- one run -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunTask:
    """Everything a run depends on. Equal tasks give byte-identical CSV logs wherever they run."""
    name: str
    scenario: Scenario
    log_path: str                   # where the caller wants the CSV (sidecar next to it)
    elf: str | None = None
    plant_params: dict = field(default_factory=dict)
    gains: dict = field(default_factory=dict)       # loop name -> {kp, ki, kd, i_limit, out_limit}
    meta: dict = field(default_factory=dict)        # added to the sidecar as "experiment"
    dt: float = 0.008
    telemetry_hz: float = 25.0
    ship: bool = False              # write to a worker-local temp dir and return the bytes
    elf_bytes: bytes | None = None  # the ELF, for workers that do not share the file system


@dataclass
class RunOutcome:
    name: str
    log: str
    error: str | None
    wall_s: float
    info: dict
    worker: str
    csv_bytes: bytes | None = None
    sidecar_text: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def lockstep_runner(task: RunTask, log_path: Path) -> dict:
    """The real thing: the firmware ELF under simavr, in lockstep with the plant."""
    from quadhil.loop.lockstep import LockstepRun
    run = LockstepRun(task.elf, task.scenario, log_path, dt=task.dt,
                      telemetry_hz=task.telemetry_hz, plant_params=dict(task.plant_params),
                      gains={k: dict(v) for k, v in task.gains.items()} or None)
    r = run.run()
    return {"sim_s": r.sim_s, "run_wall_s": r.wall_s, "realtime_factor": r.realtime_factor}


def execute_task(task: RunTask, runner=None) -> RunOutcome:
    """Run one task (in whatever process this is) and return its outcome; exceptions of the run
    become outcome.error so one failed run does not lose the others."""
    runner = runner or lockstep_runner
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="quadhil-run-")) if task.ship else None
    log_path = tmp / Path(task.log_path).name if tmp else Path(task.log_path)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    run_task = task
    try:
        if task.ship and task.elf and not Path(task.elf).exists() and task.elf_bytes:
            elf = tmp / "firmware.elf"
            elf.write_bytes(task.elf_bytes)
            run_task = replace(task, elf=str(elf))
        error, info = None, {}
        try:
            info = runner(run_task, log_path) or {}
        except Exception as e:  # noqa: BLE001 - reported per run
            error = f"{type(e).__name__}: {e}"
        sidecar = log_path.with_suffix(".json")
        if sidecar.exists():
            meta = json.loads(sidecar.read_text())
            meta.update(name=task.name, experiment=task.meta,
                        plant_overrides=dict(task.plant_params))
            if task.elf and "firmware" in meta:
                meta["firmware"] = str(task.elf)
            if error:
                meta["error"] = error
            sidecar.write_text(json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n")
        out = RunOutcome(task.name, task.log_path, error, time.perf_counter() - t0, info,
                         f"{socket.gethostname()}:{os.getpid()}")
        if tmp is not None:
            out.csv_bytes = log_path.read_bytes() if log_path.exists() else None
            out.sidecar_text = sidecar.read_text() if sidecar.exists() else None
        return out
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def materialize(outcome: RunOutcome) -> RunOutcome:
    """Write the files a remote worker shipped back to where the caller wanted them."""
    if outcome.csv_bytes is not None:
        path = Path(outcome.log)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(outcome.csv_bytes)
        if outcome.sidecar_text is not None:
            path.with_suffix(".json").write_text(outcome.sidecar_text)
        outcome.csv_bytes = outcome.sidecar_text = None
    return outcome


# --- progress ------------------------------------------------------------------------------------

class Progress:
    """Completed runs of a batch: one updating line on stderr when it is a terminal, plain lines
    otherwise."""

    def __init__(self, total: int, label: str, stream=None, tty: bool | None = None,
                 enabled: bool = True) -> None:
        self.total = total
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.enabled = enabled
        self.done = 0
        self.t0 = time.monotonic()
        self._drawn = False

    def update(self, what: str = "", failed: bool = False) -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.t0
        if self.tty:
            width = 24
            filled = round(width * self.done / max(self.total, 1))
            eta = elapsed / self.done * (self.total - self.done) if self.done else 0.0
            self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
                              f"{self.done}/{self.total}  {elapsed:6.1f} s  eta {eta:5.1f} s"
                              "\x1b[K")
            self._drawn = True
            if self.done >= self.total:
                self.stream.write("\n")
                self._drawn = False
        else:
            status = "FAILED" if failed else "done"
            self.stream.write(f"{self.label}: {self.done}/{self.total} {status}"
                              f"{' ' + what if what else ''} ({elapsed:.1f} s)\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line if the batch stopped short of its total (a tuning that
        converged before its budget)."""
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False

    def clear(self) -> None:
        """Erase the bar before other output; the next update redraws it."""
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._drawn = False


# --- executors -----------------------------------------------------------------------------------

class SerialExecutor:
    """In this process, one run after the other."""
    kind = "serial"
    remote = False

    def __init__(self) -> None:
        self.workers = 1

    def map(self, fn, items, on_done=None) -> list:
        out = []
        for i, item in enumerate(items):
            r = fn(item)
            if on_done:
                on_done(i, r)
            out.append(r)
        return out

    def describe(self) -> str:
        return "serial (1 process)"

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _mp_context():
    """Workers forked from a fresh forkserver that has imported the run machinery once (no
    threads or state inherited from this process, and 2-3x faster start-up than spawn); spawn
    where there is no forkserver."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["quadhil.experiments", "quadhil.loop.lockstep"])
        return ctx
    return multiprocessing.get_context("spawn")


class PoolExecutor(SerialExecutor):
    """A local process pool. Created on the first map with min(jobs, tasks) workers and kept
    for later maps (tuning iterations)."""
    kind = "pool"

    def __init__(self, jobs: int | None = None) -> None:
        self.jobs = jobs or os.cpu_count() or 1
        self.workers = self.jobs
        self._pool: ProcessPoolExecutor | None = None

    def map(self, fn, items, on_done=None) -> list:
        items = list(items)
        if not items:
            return []
        if self._pool is None:
            self.workers = min(self.jobs, len(items))
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=_mp_context())
        out = [None] * len(items)
        futures = {self._pool.submit(fn, item): i for i, item in enumerate(items)}
        try:
            for f in as_completed(futures):
                i = futures[f]
                try:
                    out[i] = f.result()
                except BrokenProcessPool as e:
                    raise ExperimentError(f"a worker process died ({e}); rerun with --jobs 1 "
                                          "to see the error in this process") from None
                if on_done:
                    on_done(i, out[i])
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        return out

    def describe(self) -> str:
        return f"process pool ({self.jobs} worker{'s' if self.jobs != 1 else ''})"

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor(SerialExecutor):
    """A Dask distributed cluster. Workers need the quadhil package (same version) importable;
    they need not share this machine's file system: tasks carry the ELF bytes and return the
    log bytes."""
    kind = "dask"
    remote = True

    def __init__(self, address, timeout: float = 10.0) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ExperimentError("--dask needs dask.distributed: pip install "
                                  "'dask[distributed]'") from None
        self.address = address
        try:
            self.client = Client(address, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as e:
            raise ExperimentError(f"cannot connect to the Dask scheduler at {address}: "
                                  f"{e}") from None
        info = self.client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info["workers"].values()))

    def map(self, fn, items, on_done=None) -> list:
        from distributed import as_completed as dask_as_completed
        items = list(items)
        if not items:
            return []
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(items)
        try:
            for f in dask_as_completed(futures):
                i = index[f.key]
                try:
                    out[i] = f.result()
                except Exception as e:
                    what = getattr(items[i], "name", i)
                    raise ExperimentError(f"Dask task {what} failed on the cluster: "
                                          f"{type(e).__name__}: {e} (do the workers have "
                                          "quadhil installed?)") from None
                if on_done:
                    on_done(i, out[i])
        except BaseException:
            self.client.cancel(futures)
            raise
        return out

    def describe(self) -> str:
        return f"Dask cluster at {self.address} ({self.workers} worker threads)"

    def close(self) -> None:
        self.client.close()


def make_executor(jobs: int | None = None, dask: str | None = None):
    """--dask ADDRESS: that cluster; --jobs 1: serial; otherwise a pool of --jobs (all cores)."""
    if dask:
        if jobs is not None:
            raise ExperimentError("--jobs and --dask exclude each other (the cluster decides "
                                  "its own parallelism)")
        return DaskExecutor(dask)
    if jobs is not None and jobs < 1:
        raise ExperimentError(f"--jobs must be >= 1, got {jobs}")
    jobs = jobs or os.cpu_count() or 1
    return SerialExecutor() if jobs == 1 else PoolExecutor(jobs)


def run_tasks(executor, tasks: list[RunTask], runner=None, progress: Progress | None = None,
              describe=None) -> list[RunOutcome]:
    """Run tasks on the executor; outcomes in task order, files in place."""
    tasks = list(tasks)
    if executor.remote:
        blobs: dict[str, bytes] = {}
        for t in tasks:
            if t.elf and t.elf not in blobs and Path(t.elf).exists():
                blobs[t.elf] = Path(t.elf).read_bytes()
        tasks = [replace(t, ship=True, elf_bytes=blobs.get(t.elf)) for t in tasks]
    fn = functools.partial(execute_task, runner=runner) if runner else execute_task

    def done(i, outcome):
        materialize(outcome)
        if progress:
            progress.update(describe(tasks[i]) if describe else tasks[i].name,
                            failed=not outcome.ok)
    return executor.map(fn, tasks, on_done=done)


def check_elf(elf) -> str:
    from quadhil.pio import firmware_elf_path
    path = Path(elf).resolve() if elf else firmware_elf_path()
    if not path.exists():
        raise ExperimentError(f"firmware ELF {path} not found: build it with `quadhil build`")
    return str(path)


# --- traces and step costs ----------------------------------------------------------------------

def axis_trace(log, axis: str):
    from quadhil.analysis.metrics import load_trace
    return load_trace(log, value_col=AXIS_COLUMNS[axis][0])


def setpoint_trace(log, axis: str):
    from quadhil.analysis.metrics import load_trace
    return load_trace(log, value_col=AXIS_COLUMNS[axis][1])


def step_cost(log, axis: str, objective: str = "itae", overshoot_weight: float = 1.0) -> dict:
    """Cost of a step run against the ideal step (its own setpoint column), from the step
    command on: errors are normalized by the step size, so 1.0 means "never moved".
    itae = 2 / W^2 * integral of t |e| dt over the window W (1.0 for a vehicle that never moves);
    rmse = sqrt(mean(e^2)). cost = that + overshoot_weight * O / 100."""
    from quadhil.analysis.metrics import overshoot
    if objective not in OBJECTIVES:
        raise ExperimentError(f"unknown objective {objective!r}; use one of "
                              f"{', '.join(OBJECTIVES)}")
    t, y = axis_trace(log, axis)
    ts, sp = setpoint_trace(log, axis)
    if len(ts) != len(t) or not np.array_equal(ts, t):
        sp = np.interp(t, ts, sp)
    moved = np.nonzero(sp != sp[0])[0]
    if not len(moved):
        raise ValueError(f"{log}: the setpoint of {axis} never steps")
    k = moved[0]
    size = sp[-1] - sp[0]
    tau = t[k:] - t[k]
    e = (y[k:] - sp[k:]) / size
    if not np.all(np.isfinite(e)) or len(tau) < 2:
        return {"cost": FAIL_COST, "itae": None, "rmse": None, "overshoot_pct": None}
    w = tau[-1]
    itae = float(2.0 / (w * w) * np.trapezoid(tau * np.abs(e), tau)) \
        if hasattr(np, "trapezoid") else float(2.0 / (w * w) * np.trapz(tau * np.abs(e), tau))
    rms = float(np.sqrt(np.mean(e * e)))
    os_pct = float(overshoot(y[k:], sp[0], sp[-1]))
    base = itae if objective == "itae" else rms
    cost = base + overshoot_weight * os_pct / 100.0
    return {"cost": float(cost) if math.isfinite(cost) else FAIL_COST, "itae": itae,
            "rmse": rms, "overshoot_pct": os_pct}


def step_scenario(axis: str, size: float | None, window: float | None, seed: int,
                  tail: float = TAIL_S, disturbances=None) -> Scenario:
    """The paper's step for the axis (size and window overridable), flown `tail` s longer."""
    from quadhil.analysis.metrics import WINDOW_S
    from quadhil.scenario import Disturbances, step
    w = (WINDOW_S[axis] if window is None else window)
    if w <= 0:
        raise ExperimentError(f"--window must be > 0 s, got {w:g}")
    if size is not None and (not math.isfinite(size) or size == 0):
        raise ExperimentError(f"--size must be a non-zero number, got {size!r}")
    sc = step(axis, size=size, window=w + tail, seed=seed,
              disturbances=disturbances or Disturbances())
    for _, sp in sc.schedule:
        try:
            sp.msp()            # the setpoints must fit the wire format (QH_SETPOINT)
        except ValueError as e:
            raise ExperimentError(f"--size: {e}") from None
    return sc


# --- sweeps --------------------------------------------------------------------------------------

@dataclass
class SweepRow:
    trial: str
    value: float
    log: str
    comparison: object | None       # metrics.Comparison
    error: str | None = None

    def to_dict(self, relative_to: Path | None = None) -> dict:
        c = self.comparison
        log = self.log
        if relative_to is not None and Path(log).is_relative_to(relative_to):
            log = str(Path(log).relative_to(relative_to))
        return {"trial": self.trial, "value": self.value, "log": log, "error": self.error,
                "comparison": c.to_row() if c is not None else None}


@dataclass
class SweepResult:
    spec: SweepSpec
    axis: str
    out_dir: Path
    rows: list[SweepRow]
    reference_label: str
    reference_note: str
    reference_log: str | None       # the reference trace file (measured CSV or default run)
    table_text: str
    table_markdown: str
    csv_path: Path
    markdown_path: Path
    manifest_path: Path
    plot_path: Path | None
    failures: list[str]
    wall_s: float
    executor: str
    runs: int                       # closed-loop runs flown (the values, plus a default run)

    @property
    def best(self) -> SweepRow | None:
        ok = [r for r in self.rows if r.comparison is not None]
        return min(ok, key=lambda r: r.comparison.rmse) if ok else None


def run_sweep(spec: SweepSpec, axis: str | None = None, out_dir=None, reference=None,
              ref_column: str | None = None, fixed: dict | None = None, size: float | None = None,
              window: float | None = None, seed: int = 0, elf=None, executor=None, runner=None,
              progress: bool = True, plot: bool = True, dt: float = 0.008,
              report=None, disturbances=None) -> SweepResult:
    """One closed-loop step run per value of spec, compared with `reference` (a measured trace
    CSV in the log's SI units, or a previous run log) or, without one, with the run at the
    parameter's default value. Writes per-run logs, sweep.csv, sweep.md, sweep.json and
    overlay.png into out_dir.

    executor: an executor, or a callable making one once the inputs are checked (it is then
    closed at the end); default a local pool on all cores. report(line) gets a header line."""
    from quadhil.analysis import metrics
    t_start = time.perf_counter()
    axis = axis or PARAM_AXIS[spec.names[0]]
    if axis not in AXIS_COLUMNS:
        raise ExperimentError(f"unknown axis {axis!r}; expected one of {', '.join(AXIS_COLUMNS)}")
    fixed = parse_param_overrides(fixed or {})
    clash = set(fixed) & set(spec.names)
    if clash:
        raise ExperimentError(f"--param {', '.join(sorted(clash))} is the swept parameter")
    out_dir = Path(out_dir or Path("runs") / f"sweep-{spec.label}")
    out_abs = out_dir.resolve()     # workers need not share this process's working directory
    elf = check_elf(elf) if runner is None else (str(Path(elf).resolve()) if elf else None)
    scenario = step_scenario(axis, size, window, seed, disturbances=disturbances)
    defaults = plant_defaults()
    default_vals = {n: defaults[n] for n in spec.names}

    ref_trace = None
    if reference is not None:
        reference = Path(reference)
        try:
            ref_trace = metrics.load_trace(reference, value_col=ref_column, axis=axis)
        except (OSError, ValueError) as e:
            raise ExperimentError(f"--reference: {e}") from None

    # Values, with the physics core's own validation up front (a bad value names its item).
    _preflight(scenario, dt, fixed, spec)

    tasks, trials = [], []
    for i, (v, text) in enumerate(zip(spec.values, spec.texts), 1):
        trial = f"HIL Sim #{i}"
        trials.append(trial)
        tasks.append(RunTask(
            name=f"{spec.label}={fmt_value(v)}", scenario=scenario,
            log_path=str(out_abs / f"{spec.label}-{fmt_value(v)}.csv"), elf=elf,
            plant_params={**fixed, **spec.overrides(v)}, dt=dt,
            meta={"kind": "sweep", "parameter": spec.label, "names": list(spec.names),
                  "value": v, "trial": trial, "axis": axis}))
    default_index = None
    if ref_trace is None:
        same = [i for i, v in enumerate(spec.values)
                if all(v == default_vals[n] for n in spec.names)]
        if same:
            default_index = same[0]
        else:
            tasks.append(RunTask(
                name=f"{spec.label}=default", scenario=scenario,
                log_path=str(out_abs / f"{spec.label}-default.csv"), elf=elf,
                plant_params=dict(fixed), dt=dt,
                meta={"kind": "sweep-reference", "parameter": spec.label,
                      "names": list(spec.names), "value": default_vals[spec.names[0]],
                      "axis": axis}))
            default_index = len(tasks) - 1

    executor, own = _open_executor(executor)
    try:
        if report:
            report(f"sweep {spec.label} = {', '.join(spec.texts)} on the {axis} step: "
                   f"{len(tasks)} runs, {executor.describe()}")
        bar = Progress(len(tasks), f"sweep {spec.label}", enabled=progress)
        outcomes = run_tasks(executor, tasks, runner, bar)
        described = executor.describe()
    finally:
        if own:
            executor.close()
    failures = [f"{t.name}: {o.error}" for t, o in zip(tasks, outcomes) if not o.ok]

    dv = ", ".join(f"{n} = {fmt_value(default_vals[n])}" for n in spec.names)
    if ref_trace is not None:
        meta = _sidecar(reference)
        kind = "run" if "scenario" in meta else "measured"
        ref_label = f"{'Reference run' if kind == 'run' else 'Measured'} ({reference.stem})"
        ref_note = f"Reference: {kind} trace {reference}" + \
            (f" (column {ref_column})" if ref_column else "") + "."
        ref_log = str(reference)
    else:
        ref_task = tasks[default_index]
        if not outcomes[default_index].ok:
            raise ExperimentError(f"the reference run at the default {dv} failed: "
                                  f"{outcomes[default_index].error}")
        ref_trace = axis_trace(ref_task.log_path, axis)
        where = f"{trials[default_index]}, " if default_index < len(trials) else ""
        ref_label = f"Default {spec.label}={fmt_value(default_vals[spec.names[0]])}"
        ref_note = (f"No --reference given: each run is compared with the run at the default "
                    f"{dv} ({where}{Path(ref_task.log_path).name}), so RMSE and R measure the "
                    f"distance from the default model and the best row is the one closest to it.")
        ref_log = ref_task.log_path

    rows = []
    for i, (task, outcome) in enumerate(zip(tasks[:len(trials)], outcomes)):
        if i == default_index:
            continue
        row = SweepRow(trials[i], spec.values[i], task.log_path, None, outcome.error)
        if outcome.ok:
            try:
                target = float(setpoint_trace(task.log_path, axis)[1][-1])
                row.comparison = metrics.compare(axis_trace(task.log_path, axis), ref_trace,
                                                 axis, target=target)
            except ValueError as e:
                row.error = f"metrics: {e}"
                failures.append(f"{task.name}: metrics: {e}")
        rows.append(row)

    table_rows = [(r.trial, r.value, r.comparison) for r in rows if r.comparison is not None]
    if table_rows:
        table_text = metrics.sweep_table(table_rows, markdown=False, reference_label=ref_label)
        table_md = metrics.sweep_table(table_rows, markdown=True, reference_label=ref_label)
    else:
        table_text = table_md = "(no run gave a comparison)\n"

    out_dir.mkdir(parents=True, exist_ok=True)
    plot_path = None
    plot_error = None
    if plot and table_rows:
        try:
            plot_path = _sweep_plot(spec, axis, out_dir, rows, tasks, default_index, trials,
                                    reference if reference is not None else None)
        except (ValueError, OSError) as e:
            plot_error = f"overlay plot: {e}"
            failures.append(plot_error)

    result = SweepResult(spec, axis, out_dir, rows, ref_label, ref_note, ref_log, table_text,
                         table_md, out_dir / "sweep.csv", out_dir / "sweep.md",
                         out_dir / "sweep.json", plot_path, failures,
                         time.perf_counter() - t_start, described, len(tasks))
    _write_sweep_files(result, scenario, fixed)
    return result


def _open_executor(executor):
    """(executor, owned): an instance is used as is; None or a factory makes one we close."""
    if executor is None:
        return make_executor(), True
    if not hasattr(executor, "map") and callable(executor):
        return executor(), True
    return executor, False


def _preflight(scenario: Scenario, dt: float, fixed: dict, spec: SweepSpec) -> None:
    from quadhil.vehicle.plant import make_plant
    try:
        make_plant(scenario, dt, dict(fixed))
    except ValueError as e:
        raise ExperimentError(f"--param: {e}") from None
    for i, (v, text) in enumerate(zip(spec.values, spec.texts), 1):
        try:
            make_plant(scenario, dt, {**fixed, **spec.overrides(v)})
        except ValueError as e:
            raise ExperimentError(f"sweep {spec.label}: item {i} of {len(spec.values)}, "
                                  f"{text!r}: {e}") from None


def _sidecar(csv_path) -> dict:
    p = Path(csv_path).with_suffix(".json")
    try:
        return json.loads(p.read_text()) if p.exists() else {}
    except (OSError, json.JSONDecodeError):
        return {}


def _sweep_plot(spec, axis, out_dir, rows, tasks, default_index, trials, reference):
    from quadhil.analysis.plot import overlay_plot
    runs = []
    if reference is None:
        runs.append((f"{spec.label}={fmt_value(tasks[default_index].meta['value'])} "
                     "(default, reference)", tasks[default_index].log_path))
    runs += [(f"{spec.label}={fmt_value(r.value)}", r.log) for r in rows
             if r.comparison is not None]
    return overlay_plot(runs, axis, out_dir / "overlay.png", reference=reference,
                        title=f"{axis} step, {spec.label} sweep")


SWEEP_CSV_COLUMNS = ["trial", "parameter", "value", "rmse", "rmse_unit", "rmse_display",
                     "display_unit", "r", "overshoot_pct", "fmed_hz", "onset_s", "ref_onset_s",
                     "duration_s", "best", "log", "error"]


def _write_sweep_files(res: SweepResult, scenario: Scenario, fixed: dict) -> None:
    angle = res.axis in ANGLE_AXES
    scale, unit = (180.0 / math.pi, "deg") if angle else (1.0, "m")
    best = res.best
    with open(res.csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SWEEP_CSV_COLUMNS)
        for r in res.rows:
            c = r.comparison
            if c is None:
                w.writerow([r.trial, res.spec.label, repr(r.value)] + [""] * 11
                           + [r.log, r.error or ""])
                continue
            w.writerow([r.trial, res.spec.label, repr(r.value), repr(c.rmse), c.unit,
                        repr(c.rmse * scale), unit, repr(c.r), repr(c.overshoot_a_pct),
                        repr(c.fmed_a_hz), repr(c.onset_a_s), repr(c.onset_b_s),
                        repr(c.duration_s), int(r is best), r.log, ""])
        ref = next((r.comparison for r in res.rows if r.comparison is not None), None)
        if ref is not None:
            w.writerow([res.reference_label, res.spec.label, "", "", "", "", "", "",
                        repr(ref.overshoot_b_pct), repr(ref.fmed_b_hz), "", repr(ref.onset_b_s),
                        "", 0, res.reference_log or "", ""])
    md = [f"# {res.axis} step: {res.spec.label} sweep", "",
          res.reference_note, "",
          res.table_markdown.rstrip(), ""]
    if res.plot_path:
        md += [f"![{res.axis} step, {res.spec.label} sweep]({res.plot_path.name})", ""]
    if res.failures:
        md += ["Failures:", ""] + [f"- {f}" for f in res.failures] + [""]
    res.markdown_path.write_text("\n".join(md))
    manifest = {
        "kind": "sweep", "parameter": res.spec.label, "names": list(res.spec.names),
        "values": list(res.spec.values), "axis": res.axis,
        "step_size": scenario.step_size, "duration_s": scenario.duration, "seed": scenario.seed,
        "fixed_params": fixed, "reference_label": res.reference_label,
        "reference_note": res.reference_note,
        "reference_log": _relative(res.reference_log, res.out_dir.resolve()),
        "rows": [r.to_dict(res.out_dir.resolve()) for r in res.rows],     # logs: file names
        "best": best.trial if best else None, "plot": res.plot_path.name if res.plot_path else None,
        "failures": res.failures, "wall_s": res.wall_s, "executor": res.executor,
        "runs": res.runs,
    }
    res.manifest_path.write_text(json.dumps(manifest, indent=2, default=str) + "\n")


def _relative(path, folder: Path):
    if path is None:
        return None
    p = Path(path).resolve()
    return str(p.relative_to(folder)) if p.is_relative_to(folder) else str(path)


def sweep_rows_equal_key(res: SweepResult) -> list[dict]:
    """The metric rows of a sweep, for comparing two executions (no paths, no timings)."""
    return [{"trial": r.trial, "value": r.value, "error": r.error,
             "comparison": r.comparison.to_row() if r.comparison else None} for r in res.rows]


# --- gain tuning ---------------------------------------------------------------------------------

def f32(v: float) -> float:
    """What a gain becomes on the wire (QH_SET_GAINS carries f32)."""
    return float(np.float32(v))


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
        d = {k: v for k, v in asdict(self).items()}
        for k in ("out_dir", "start_log", "best_log", "plot_path"):
            d[k] = str(d[k]) if d[k] is not None else None
        d["keys"] = list(self.keys)
        d["improved"] = self.improved
        return d


class _Tuner:
    """Maps a point x (log2 of gain / default, per tuned key) to a closed-loop cost; every
    distinct f32 gain set is flown once. prefetch() flies a batch on the executor; cost() reads
    the cache, so the optimizer's own calls are cheap and happen in a deterministic order."""

    def __init__(self, *, axis, loop, keys, start, base_gains, scenario, elf, fixed, executor,
                 runner, objective, overshoot_weight, budget, work_dir, progress, report, dt):
        self.axis, self.loop, self.keys = axis, loop, keys
        self.defaults = default_gains()[loop]
        self.start = start
        self.base_gains = base_gains
        self.scenario, self.elf, self.fixed, self.dt = scenario, elf, fixed, dt
        self.executor, self.runner = executor, runner
        self.objective, self.overshoot_weight = objective, overshoot_weight
        self.budget = budget
        self.work_dir = work_dir
        self.progress = progress
        self.report = report
        self.cache: dict[tuple, dict] = {}
        self.history: list[dict] = []
        self.iteration = 0

    def gains_of(self, x) -> dict[str, float]:
        g = dict(self.start)
        for k, xi in zip(self.keys, x):
            g[k] = f32(self.defaults[k] * 2.0 ** float(xi))
        return g

    def x_of(self, gains) -> np.ndarray:
        return np.array([math.log2(gains[k] / self.defaults[k]) for k in self.keys])

    def key(self, gains) -> tuple:
        return tuple(gains[k] for k in GAIN_KEYS)

    def prefetch(self, xs) -> None:
        todo, keys = [], set()
        for x in xs:
            g = self.gains_of(x)
            k = self.key(g)
            if k in self.cache or k in keys:
                continue
            if len(self.history) + len(todo) >= self.budget:
                break
            keys.add(k)
            todo.append(g)
        if not todo:
            return
        tasks = []
        for g in todo:
            n = len(self.history) + len(tasks) + 1
            gains = {**self.base_gains, self.loop: g}
            tasks.append(RunTask(
                name=f"eval-{n:04d}", scenario=self.scenario,
                log_path=str(self.work_dir / f"eval-{n:04d}.csv"), elf=self.elf,
                plant_params=dict(self.fixed), gains=gains, dt=self.dt,
                meta={"kind": "tune-eval", "eval": n, "axis": self.axis, "loop": self.loop,
                      "gains": g}))
        outcomes = run_tasks(self.executor, tasks, self.runner, self.progress,
                             describe=lambda t: " ".join(
                                 f"{k}={t.gains[self.loop][k]:.4g}" for k in self.keys))
        for task, g, out in zip(tasks, todo, outcomes):
            rec = {"eval": task.meta["eval"], "iteration": self.iteration,
                   **{k: g[k] for k in self.keys}, "cost": FAIL_COST, "itae": None,
                   "rmse": None, "overshoot_pct": None, "error": out.error,
                   "log": task.log_path}
            if out.ok:
                try:
                    rec.update(step_cost(task.log_path, self.axis, self.objective,
                                         self.overshoot_weight))
                except ValueError as e:
                    rec["error"] = f"metrics: {e}"
            self.cache[self.key(g)] = rec
            self.history.append(rec)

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
        self.say_iteration()
        self.iteration += 1
        return out

    def best(self) -> dict:
        return min(self.history, key=lambda r: (r["cost"], r["eval"]))

    def say_iteration(self) -> None:
        if not self.history:
            return
        b = self.best()
        gains = "  ".join(f"{k}={b[k]:.4g}" for k in self.keys)
        if self.progress:
            self.progress.clear()
        self.report(f"iter {self.iteration:3d}  evals {len(self.history):3d}/{self.budget}  "
                    f"best cost {b['cost']:.4f}  {gains}")


def tune_gains(axis: str, loop: str | None = None, base_gains: dict | None = None,
               start: dict | None = None, keys=TUNE_KEYS, bounds: dict | None = None,
               budget: int = 40, method: str = "nelder-mead", objective: str = "itae",
               overshoot_weight: float = 1.0, window: float | None = None,
               size: float | None = None, seed: int = 0, fixed: dict | None = None, elf=None,
               executor=None, runner=None, out_dir=None, progress: bool = True, report=print,
               dt: float = 0.008, keep_evals: bool = False,
               disturbances=None) -> TuneResult:
    """Tune `keys` of `loop` (default: the axis's loop) on the paper's step for `axis`.

    base_gains: the gains of every loop as on the target (default protocol.toml); start: the
    loop's starting gains (default base_gains[loop]). Bounds are factors of the protocol.toml
    defaults (TUNE_BOUNDS, overridable per gain), searched in log2 space. method
    "nelder-mead" (default): bounded Nelder-Mead from the start, its initial simplex flown as one
    parallel batch, then one run at a time - the better use of a small budget; "de":
    differential_evolution (seeded, deferred updating, every generation flown in parallel) -
    the better use of many workers. At most `budget` closed-loop runs; the start is always one
    of them, so the result is never worse than it."""
    from scipy import optimize
    t_start = time.perf_counter()
    if axis not in AXIS_LOOP:
        raise ExperimentError(f"unknown axis {axis!r}; expected one of {', '.join(AXIS_LOOP)}")
    if method not in METHODS:
        raise ExperimentError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    if objective not in OBJECTIVES:
        raise ExperimentError(f"unknown objective {objective!r}; use one of "
                              f"{', '.join(OBJECTIVES)}")
    defaults_all = default_gains()
    loop = loop or AXIS_LOOP[axis]
    if loop not in defaults_all:
        raise ExperimentError(f"unknown loop {loop!r}; loops are {', '.join(defaults_all)}")
    keys = tuple(keys)
    bad = [k for k in keys if k not in GAIN_KEYS]
    if bad or not keys or len(set(keys)) != len(keys):
        raise ExperimentError(f"gains to tune: {', '.join(keys) or 'none'}; choose distinct "
                              f"names among {', '.join(GAIN_KEYS)}")
    if budget < 2:
        raise ExperimentError(f"--budget must be >= 2 runs, got {budget}")
    if overshoot_weight < 0:
        raise ExperimentError("--overshoot-weight must be >= 0")
    base = {n: dict(g) for n, g in (base_gains or defaults_all).items()}
    start_g = {k: f32(v) for k, v in {**defaults_all[loop], **base.get(loop, {}),
                                      **(start or {})}.items()}
    rel = parse_bounds(bounds, keys)
    d = defaults_all[loop]
    abs_bounds = {k: (d[k] * lo, d[k] * hi) for k, (lo, hi) in rel.items()}
    for k in keys:
        lo, hi = abs_bounds[k]
        if not lo * (1 - 1e-6) <= start_g[k] <= hi * (1 + 1e-6):
            raise ExperimentError(f"start {loop}.{k} = {start_g[k]:.6g} is outside its bounds "
                                  f"[{lo:.6g}, {hi:.6g}] ({rel[k][0]:g}x to {rel[k][1]:g}x the "
                                  f"default {d[k]:g}); widen them with --bounds")
    # Gains other than the tuned loop travel only if they differ from the firmware defaults.
    base_gains = {n: g for n, g in base.items()
                  if n != loop and any(f32(g[k]) != f32(defaults_all[n][k]) for k in GAIN_KEYS)}
    fixed = parse_param_overrides(fixed or {})
    elf = check_elf(elf) if runner is None else (str(Path(elf).resolve()) if elf else None)
    scenario = step_scenario(axis, size, window, seed, tail=0.0, disturbances=disturbances)
    out_dir = Path(out_dir or Path("runs") / f"tune-{loop}")
    out_dir.mkdir(parents=True, exist_ok=True)
    work = (out_dir / "evals").resolve() if keep_evals \
        else Path(tempfile.mkdtemp(prefix="quadhil-tune-"))
    lo_x = np.array([math.log2(rel[k][0]) for k in keys])
    hi_x = np.array([math.log2(rel[k][1]) for k in keys])

    executor, own = _open_executor(executor)
    report(f"tuning {loop} ({', '.join(keys)}) on the {axis} step with {method}, budget "
           f"{budget} runs, {executor.describe()}")
    bar = Progress(budget, f"tune {loop}", enabled=progress)
    tuner = _Tuner(axis=axis, loop=loop, keys=keys, start=start_g, base_gains=base_gains,
                   scenario=scenario, elf=elf, fixed=fixed, executor=executor, runner=runner,
                   objective=objective, overshoot_weight=overshoot_weight, budget=budget,
                   work_dir=work, progress=bar, report=report, dt=dt)
    x0 = np.clip(tuner.x_of(start_g), lo_x, hi_x)
    try:
        if method == "de":
            m = len(keys)
            pop = max(5, min(5 * m, budget // 4))
            gens = max(0, budget // pop - 1)
            init = _latin_hypercube(pop - 1, lo_x, hi_x, seed)
            init = np.vstack([x0, init])
            kw = {"rng": seed} if "rng" in inspect.signature(
                optimize.differential_evolution).parameters else {"seed": seed}
            optimize.differential_evolution(
                tuner.cost, list(zip(lo_x, hi_x)), init=init, maxiter=gens, polish=False,
                updating="deferred", workers=tuner.map, tol=1e-3, **kw)
        else:
            simplex = [x0]
            for i in range(len(keys)):
                x = x0.copy()
                x[i] = x[i] + 0.5 if x[i] + 0.5 <= hi_x[i] else x[i] - 0.5
                simplex.append(x)
            # The initial simplex is known up front: fly it as one parallel batch.
            tuner.prefetch(simplex)

            def each(xk, *_):
                tuner.say_iteration()
                tuner.iteration += 1
            optimize.minimize(tuner.cost, x0, method="Nelder-Mead",
                              bounds=list(zip(lo_x, hi_x)), callback=each,
                              options={"maxfev": budget, "initial_simplex": np.array(simplex),
                                       "xatol": 0.01, "fatol": 1e-4})
        if not tuner.history:
            tuner.prefetch([x0])
        described = executor.describe()
    finally:
        bar.close()
        if own:
            executor.close()

    first, best = tuner.history[0], tuner.best()
    start_log = _keep(Path(first["log"]), out_dir / "start.csv", f"{loop} start")
    best_log = _keep(Path(best["log"]), out_dir / "best.csv", f"{loop} tuned")
    if not keep_evals:
        shutil.rmtree(work, ignore_errors=True)
    best_g = dict(start_g)
    best_g.update({k: best[k] for k in keys})
    plot_path = None
    if start_log and best_log:
        try:
            from quadhil.analysis.plot import overlay_plot
            plot_path = overlay_plot([(f"start (cost {first['cost']:.3f})", start_log),
                                      (f"tuned (cost {best['cost']:.3f})", best_log)], axis,
                                     out_dir / "tune.png", title=f"{axis} step: {loop} tuning")
        except (ValueError, OSError):
            plot_path = None
    for rec in tuner.history:
        rec["log"] = None
    result = TuneResult(axis, loop, keys, method, objective, budget, seed, abs_bounds, start_g,
                        best_g, first["cost"], best["cost"], len(tuner.history), tuner.history,
                        out_dir, start_log, best_log, plot_path, time.perf_counter() - t_start,
                        described)
    (out_dir / "tune.json").write_text(json.dumps({"kind": "tune", **result.to_dict()},
                                                  indent=2, default=str) + "\n")
    with open(out_dir / "history.csv", "w", newline="") as f:
        cols = ["eval", "iteration", *keys, "cost", "itae", "rmse", "overshoot_pct", "error"]
        w = csv.writer(f)
        w.writerow(cols)
        for rec in tuner.history:
            w.writerow(["" if rec.get(c) is None else rec[c] for c in cols])
    return result


def _latin_hypercube(n: int, lo, hi, seed: int) -> np.ndarray:
    if n <= 0:
        return np.empty((0, len(lo)))
    from scipy.stats import qmc
    kw = {"rng": seed} if "rng" in inspect.signature(qmc.LatinHypercube).parameters \
        else {"seed": seed}
    return qmc.scale(qmc.LatinHypercube(d=len(lo), **kw).random(n), lo, hi)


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
