"""Where a batch of runs flies: in this process, on a local process pool, or on a Dask
distributed cluster, with identical results (every run is a deterministic lockstep run whose
inputs are all in its RunTask)."""

from __future__ import annotations

import functools
import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.progress import Progress
from quadhil.experiments.tasks import RunOutcome, RunTask, execute_task, materialize

# What a pool's forkserver imports once, so that each forked worker starts with the run
# machinery loaded: the task runner and the lockstep loop it drives.
FORKSERVER_PRELOAD = ["quadhil.experiments.tasks", "quadhil.loop.lockstep"]


class Executor:
    """What every executor has: map(fn, items, on_done=None) -> the results in item order,
    calling on_done(i, result) as each completes; describe() -> a line for the user; workers;
    remote (True: the workers do not share this machine's file system); close()."""
    remote = False
    workers = 1

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialExecutor(Executor):
    """In this process, one run after the other."""

    def map(self, fn, items, on_done=None) -> list:
        items = list(items)
        return _in_order(((i, fn(item)) for i, item in enumerate(items)), len(items), on_done)

    def describe(self) -> str:
        return "serial (1 process)"


def _in_order(completed, n: int, on_done) -> list:
    """Results of (index, result) pairs arriving in any order, as a list in index order."""
    out = [None] * n
    for i, result in completed:
        out[i] = result
        if on_done:
            on_done(i, result)
    return out


def _mp_context():
    """Workers forked from a fresh forkserver that has imported the run machinery once (no
    threads or state inherited from this process, and 2-3x faster start-up than spawn); spawn
    where there is no forkserver."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(FORKSERVER_PRELOAD)
        return ctx
    return multiprocessing.get_context("spawn")


def _worker_signals() -> None:
    """In a pool worker: SIGTERM interrupts the run as Ctrl-C would (its log records it as
    interrupted by SIGTERM); the worker then takes the pool's next item, if any is left."""
    def stop(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)
    signal.signal(signal.SIGTERM, stop)


class PoolExecutor(Executor):
    """A local process pool. Created on the first map with min(jobs, tasks) workers and kept
    for later maps (tuning iterations)."""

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
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=_mp_context(),
                                             initializer=_worker_signals)
        futures = {self._pool.submit(fn, item): i for i, item in enumerate(items)}
        try:
            return _in_order(((futures[f], self._result(f)) for f in as_completed(futures)),
                             len(items), on_done)
        except BaseException:
            for f in futures:           # nothing more is dispatched
                f.cancel()
            self._stop_workers()
            raise

    def _stop_workers(self) -> None:
        """The runs in flight stop too: each worker's SIGTERM ends its run as interrupted
        (_worker_signals), its log and sidecar closed, instead of the pool waiting for it."""
        for pid in list(getattr(self._pool, "_processes", None) or {}):
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass

    @staticmethod
    def _result(future):
        try:
            return future.result()
        except BrokenProcessPool as e:
            raise ExperimentError(f"a worker process died ({e}); rerun with --jobs 1 "
                                  "to see the error in this process") from None

    def describe(self) -> str:
        return f"process pool ({self.jobs} worker{'s' if self.jobs != 1 else ''})"

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor(Executor):
    """A Dask distributed cluster. Workers need the quadhil package (same version) importable;
    they need not share this machine's file system: tasks carry the ELF bytes and return the
    log bytes."""
    remote = True

    def __init__(self, address, timeout: float = 10.0) -> None:
        try:
            from distributed import Client     # optional: only --dask needs it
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
        from distributed import as_completed as dask_as_completed      # optional, as above
        items = list(items)
        if not items:
            return []
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            return _in_order(((index[f.key], self._result(f, items[index[f.key]]))
                              for f in dask_as_completed(futures)), len(items), on_done)
        except BaseException:
            self.client.cancel(futures)
            raise

    @staticmethod
    def _result(future, item):
        try:
            return future.result()
        except Exception as e:
            what = getattr(item, "name", item)
            raise ExperimentError(f"Dask task {what} failed on the cluster: "
                                  f"{type(e).__name__}: {e} (do the workers have "
                                  "quadhil installed?)") from None

    def describe(self) -> str:
        return f"Dask cluster at {self.address} ({self.workers} worker threads)"

    def close(self) -> None:
        self.client.close()


def make_executor(jobs: int | None = None, dask: str | None = None) -> Executor:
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


@contextmanager
def opened(executor):
    """The executor to fly on: an instance is used as is; None (a local pool on all cores) or a
    factory, called once the inputs are checked, makes one that is closed on leaving."""
    if executor is not None and (hasattr(executor, "map") or not callable(executor)):
        yield executor
        return
    made = make_executor() if executor is None else executor()
    try:
        yield made
    finally:
        made.close()


@contextmanager
def open_batch(executor, total: int, label: str, progress: bool = True, report=None,
               header: str = ""):
    """(executor, progress bar) for a batch of `total` runs: the executor opened as by
    opened(), then report(header + what it is), and the bar ended on leaving."""
    with opened(executor) as ex:
        if report:
            report(f"{header}, {ex.describe()}")
        bar = Progress(total, label, enabled=progress)
        try:
            yield ex, bar
        finally:
            bar.close()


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
