"""Benchmark of sweep throughput: closed-loop runs (firmware ELF under simavr, lockstep with the
plant) per minute, serially in this process against the local process pool and, optionally, a
Dask cluster.

    python bench/bench_sweep.py [--spec kx=0.65,1,1.25,1.5,2,5] [--axis x] [--jobs N]
                                [--dask tcp://host:8786 | --dask-local N] [--repeat R]

The default is the paper-like x sweep (Table 5): 6 values, each a 0.75 m x step flown 1 s lead +
10 s window + 1 s tail = 12 s emulated. Every configuration's logs are checked byte for byte
against the serial ones, so the figures are for identical work.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from quadhil import experiments as ex


def one_sweep(spec, axis, out: Path, executor, window) -> tuple[float, dict[str, bytes], int]:
    t0 = time.perf_counter()
    res = ex.run_sweep(spec, axis=axis, out_dir=out, executor=executor, window=window,
                       progress=False, plot=False)
    wall = time.perf_counter() - t0
    if res.failures:
        raise SystemExit(f"sweep failed: {res.failures}")
    logs = {p.name: p.read_bytes() for p in out.glob("*.csv") if p.name != "sweep.csv"}
    return wall, logs, res.runs


def measure(label, make_executor, spec, axis, window, repeat, tmp: Path, reference=None):
    walls, runs, logs = [], 0, None
    executor = make_executor()
    try:
        desc = executor.describe()
        for i in range(repeat):
            wall, logs, runs = one_sweep(spec, axis, tmp / f"{label}-{i}", executor, window)
            walls.append(wall)
    finally:
        executor.close()
    if reference is not None and logs != reference:
        raise SystemExit(f"{label}: logs differ from the serial run's")
    best, med = min(walls), statistics.median(walls)
    print(f"{label:8s} {desc:40s} {runs:3d} runs  best {best:6.2f} s  median {med:6.2f} s  "
          f"{60 * runs / best:6.1f} runs/min", flush=True)
    return best, runs, logs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--spec", default="kx=0.65,1,1.25,1.5,2,5")
    p.add_argument("--axis", default="x")
    p.add_argument("--window", type=float, help="s after the step (default: the paper's)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="pool size (default: all cores)")
    p.add_argument("--dask", help="also measure this Dask scheduler")
    p.add_argument("--dask-local", type=int, metavar="N",
                   help="also measure a local Dask cluster of N worker processes")
    p.add_argument("--repeat", type=int, default=2, help="sweeps per configuration (best of)")
    args = p.parse_args(argv)

    spec = ex.parse_sweep_spec(args.spec)
    ex.check_elf(None)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    print(f"sweep:   {args.spec} on the {args.axis} step"
          f"{'' if args.window is None else f', window {args.window:g} s'}, "
          f"best of {args.repeat}")
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        # Warm caches (ELF, imports) so the serial figure is not penalized.
        ex.run_sweep(ex.parse_sweep_spec(f"{spec.names[0]}={spec.texts[0]}"), axis=args.axis,
                     out_dir=tmp / "warm", executor=ex.SerialExecutor(), window=1.0,
                     progress=False, plot=False)
        serial, runs, logs = measure("serial", ex.SerialExecutor, spec, args.axis, args.window,
                                     args.repeat, tmp)
        pool, _, _ = measure("pool", lambda: ex.PoolExecutor(args.jobs), spec, args.axis,
                             args.window, args.repeat, tmp, logs)
        # Runs of equal length cannot be split: n of them on j workers take ceil(n / j) rounds.
        bound = runs / math.ceil(runs / args.jobs)
        print(f"pool speed-up: {serial / pool:.2f}x on {args.jobs} workers "
              f"({100 * serial / pool / args.jobs:.0f}% parallel efficiency; {runs} equal runs "
              f"allow at most {bound:.2f}x)")
        cluster = None
        address = args.dask
        if args.dask_local:
            from distributed import LocalCluster
            cluster = LocalCluster(n_workers=args.dask_local, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            address = cluster.scheduler_address
        try:
            if address:
                d, _, _ = measure("dask", lambda: ex.DaskExecutor(address), spec, args.axis,
                                  args.window, args.repeat, tmp, logs)
                print(f"dask speed-up: {serial / d:.2f}x")
        finally:
            if cluster is not None:
                cluster.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
