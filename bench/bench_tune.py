#!/usr/bin/env python3
"""Long tuning runs on the firmware under the emulator, printing their figures:

    .venv/bin/python bench/bench_tune.py compare   [--budget 30] [--jobs 2]
        pitch + pos_x on the x step, in sequence (--budget per stage) against jointly (twice
        --budget in one 6-gain search, so the same runs): the x step's cost of each result and
        the pitch step's cost of its pitch gains
    .venv/bin/python bench/bench_tune.py cascade   [--budget 30] [--jobs 2]
        `tune --loops pitch,pos_x --axis x`: the before/after table and the wall time
    .venv/bin/python bench/bench_tune.py robust    [--budget 30] [--jobs 2] [--axis pitch]
        `tune --robust` against a nominal tuning of the same budget: both results' worst case
        over the variation set, the robust run's table and wall times
    .venv/bin/python bench/bench_tune.py reference [--budget 30] [--jobs 2]
        `tune --reference` on a trace flown with pitch kp 1.4x, kd 0.8x the defaults: the
        recovered gains' error

Every run starts from the factory gains. Wall times are of this machine as loaded as it is.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from quadhil import experiments as ex
from quadhil.board.gains import default_gains
from quadhil.experiments.robust import flights as variation_flights
from quadhil.experiments.tune_report import summary_lines

TRUE_PITCH = {"kp": default_gains()["pitch"]["kp"] * 1.4,
              "kd": default_gains()["pitch"]["kd"] * 0.8}


def tune(out: Path, jobs: int, **kw):
    t0 = time.perf_counter()
    with ex.PoolExecutor(jobs) as pool:
        res = ex.tune_gains(executor=pool, out_dir=out, progress=False, report=lambda s: None,
                            **kw)
    return res, time.perf_counter() - t0


def fly_cost(gains: dict, axis: str, out: Path, flights=None) -> float:
    """The worst step cost of `gains` (loop -> gains) over `flights` (default: the nominal
    step)."""
    sc = ex.step_scenario(axis, None, None, 0, tail=0.0)
    flights = flights or variation_flights(axis, sc, {}, robust=False)
    costs = []
    for f in flights:
        task = ex.RunTask(f.file_name, f.scenario, str(out / f"{f.file_name}.csv"),
                          elf=ex.check_elf(None), plant_params=dict(f.plant), gains=gains)
        outcome = ex.execute_task(task)
        costs.append(ex.step_cost(task.log_path, axis)["cost"] if outcome.ok else ex.FAIL_COST)
    return max(costs)


def show(res, wall: float, label: str) -> None:
    print(f"== {label}: {res.runs} closed-loop runs in {wall:.1f} s wall "
          f"({os.cpu_count()} cores, shared)")
    print("\n".join(summary_lines(res)))
    for lp in res.loops:
        print(f"  {lp}: " + "  ".join(f"{k}={res.start[lp][k]:.4g}->{res.best[lp][k]:.4g}"
                                      for k in ("kp", "ki", "kd")))
    print()


def compare(a, tmp: Path) -> None:
    seq, seq_wall = tune(tmp / "seq", a.jobs, axis="x", loops=("pitch", "pos_x"),
                         budget=a.budget, strategy="sequential")
    joint, joint_wall = tune(tmp / "joint", a.jobs, axis="x", loops=("pitch", "pos_x"),
                             budget=2 * a.budget, strategy="joint")
    show(seq, seq_wall, "sequential")
    show(joint, joint_wall, "joint")
    print(f"{'':12s} {'x-step cost':>12s} {'pitch-step cost':>16s} {'runs':>6s} {'wall s':>7s}")
    print(f"{'default':12s} {seq.start_cost:12.4f} "
          f"{fly_cost({}, 'pitch', tmp):16.4f} {'':>6s} {'':>7s}")
    for name, res, wall in (("sequential", seq, seq_wall), ("joint", joint, joint_wall)):
        pitch = fly_cost({"pitch": res.best["pitch"]}, "pitch", tmp)
        print(f"{name:12s} {res.best_cost:12.4f} {pitch:16.4f} {res.runs:6d} {wall:7.1f}")


def robust(a, tmp: Path) -> None:
    nominal, nominal_wall = tune(tmp / "nominal", a.jobs, axis=a.axis, budget=a.budget)
    rob, rob_wall = tune(tmp / "robust", a.jobs, axis=a.axis, budget=a.budget, robust=True)
    show(rob, rob_wall, "robust")
    sc = ex.step_scenario(a.axis, None, None, 0, tail=0.0)
    flights = variation_flights(a.axis, sc, {}, robust=True)
    loop = nominal.loops[0]
    print(f"worst case over the variation set ({', '.join(f.name for f in flights)}):")
    print(f"  default gains        {fly_cost({}, a.axis, tmp, flights):.4f}")
    worst = fly_cost({loop: nominal.best[loop]}, a.axis, tmp, flights)
    print(f"  nominal-tuned gains  {worst:.4f}  (tuning: {nominal.runs} runs, "
          f"{nominal_wall:.1f} s)")
    print(f"  robust-tuned gains   {rob.best_cost:.4f}  (tuning: {rob.runs} runs, "
          f"{rob_wall:.1f} s)")


def reference(a, tmp: Path) -> None:
    truth = {**default_gains()["pitch"], **TRUE_PITCH}
    sc = ex.step_scenario("pitch", None, None, 0, tail=ex.TAIL_S)
    ref = tmp / "reference.csv"
    out = ex.execute_task(ex.RunTask("reference", sc, str(ref), elf=ex.check_elf(None),
                                     gains={"pitch": truth}))
    assert out.ok, out.error
    res, wall = tune(tmp / "ref", a.jobs, axis="pitch", keys=("kp", "kd"), budget=a.budget,
                     reference=ref)
    show(res, wall, "reference")
    for k, v in TRUE_PITCH.items():
        got = res.best["pitch"][k]
        print(f"  {k}: true {v:.4g}, recovered {got:.4g}, error {100 * (got / v - 1):+.2f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["compare", "cascade", "robust", "reference"])
    ap.add_argument("--budget", type=int, default=30, help="candidates per stage")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--axis", default="pitch", help="robust: the step to tune on")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if a.what == "cascade":
            res, wall = tune(tmp / "cascade", a.jobs, axis="x", loops=("pitch", "pos_x"),
                             budget=a.budget)
            show(res, wall, "cascade")
        else:
            {"compare": compare, "robust": robust, "reference": reference}[a.what](a, tmp)


if __name__ == "__main__":
    main()
