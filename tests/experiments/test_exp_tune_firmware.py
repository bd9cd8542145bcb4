"""Tuning on the firmware under the emulator: cascaded pitch + pos_x improves the x step, robust
tuning beats nominal tuning in the worst case, and `--reference` recovers the gains that flew a
trace. Small budgets; bench/bench_tune.py runs the long versions."""

import json
from pathlib import Path

import pytest

from quadhil import experiments as ex
from quadhil.board.gains import default_gains
from quadhil.experiments.robust import flights

QUIET = dict(progress=False, report=lambda s: None)


@pytest.fixture(scope="module")
def pool():
    with ex.PoolExecutor(2) as p:
        yield p


def worst_case(gains: dict, axis: str, window: float, elf: str, out: Path) -> float:
    """`gains` flown over the robust variation set, on its own (no tuning code): the worst
    step cost."""
    sc = ex.step_scenario(axis, None, window, 0)
    costs = []
    for f in flights(axis, sc, {}, robust=True):
        task = ex.RunTask(f.file_name, f.scenario, str(out / f"{f.file_name}.csv"), elf=elf,
                          plant_params=dict(f.plant), gains=gains)
        assert ex.execute_task(task).ok
        costs.append(ex.step_cost(task.log_path, axis)["cost"])
    return max(costs)


def test_cascaded_pitch_then_pos_x_improves_the_x_step(tmp_path, firmware, pool):
    """Measured (budget 10 per stage, x window 5 s): the x step's cost 0.136 with the factory
    gains, 0.105 after pitch (on the pitch step) then pos_x (on the x step)."""
    res = ex.tune_gains("x", loops=("pos_x", "pitch"), budget=10, window=5.0, elf=firmware,
                        executor=pool, out_dir=tmp_path / "t", **QUIET)
    assert res.strategy == "sequential"
    assert [(st.loops, st.axis) for st in res.stages] == [(("pitch",), "pitch"),
                                                          (("pos_x",), "x")]
    assert res.best_cost < res.start_cost                  # the x step, from the factory gains
    assert all(st.best_cost <= st.start_cost for st in res.stages)
    # Stage 2 flew on top of stage 1's pitch gains; the x step's "start" row on the factory's.
    flown = {w: json.loads((tmp_path / "t" / "x" / f"{w}.json").read_text())["gains"]
             for w in ("start", "tuned")}
    assert flown["tuned"]["pitch"] == res.stages[0].best["pitch"] == res.best["pitch"]
    assert flown["start"]["pitch"] == default_gains()["pitch"]
    assert [r["scenario"] for r in res.scenarios] == ["pitch", "x"]
    x = res.scenarios[1]
    assert x["tuned"]["cost"] == res.best_cost and x["start"]["cost"] == res.start_cost


def test_robust_beats_nominal_in_the_worst_case(tmp_path, firmware, pool):
    """Pitch, kp/ki/kd, kd held to at most 2x its default (a D gain an engineer caps for
    noise), budget 15 each, 2 s window. Measured worst case over the variation set: nominal-
    tuned gains 0.122 (light-low-drag: tuned to the edge for the nominal vehicle), robust-tuned
    0.071. The robust search starts from the nominal optimum, so it is never worse; with 10-12
    candidates it found nothing better than that start (a tie), with 14-18 the ratio was
    0.56-0.77."""
    kw = dict(budget=15, window=2.0, bounds={"kd": (0.25, 2.0)}, elf=firmware, executor=pool,
              **QUIET)
    nominal = ex.tune_gains("pitch", out_dir=tmp_path / "n", **kw)
    robust = ex.tune_gains("pitch", robust=True, out_dir=tmp_path / "r", **kw)
    nominal_worst = worst_case({"pitch": nominal.best["pitch"]}, "pitch", 2.0, firmware,
                               tmp_path)
    robust_worst = worst_case({"pitch": robust.best["pitch"]}, "pitch", 2.0, firmware, tmp_path)
    assert robust_worst == pytest.approx(robust.best_cost, rel=1e-9)    # what it reports
    assert robust_worst < nominal_worst
    assert robust.runs == sum(st.runs for st in robust.stages) + 5     # + the start rows


def test_reference_recovers_the_gains_that_flew_it(tmp_path, firmware, pool):
    """A pitch trace flown with kp 1.4x and kd 0.8x the defaults, tuned for from the
    defaults on kp and kd, budget 20, 2 s window. Measured: kp -0.07 %, kd +1.2 %, RMSE to the
    trace 0.03 deg (0.97 deg at the start); the tolerance is 2 %."""
    true = {**default_gains()["pitch"], "kp": default_gains()["pitch"]["kp"] * 1.4,
            "kd": default_gains()["pitch"]["kd"] * 0.8}
    ref = tmp_path / "flight.csv"
    out = ex.execute_task(ex.RunTask("flight", ex.step_scenario("pitch", None, 2.0, 0),
                                     str(ref), elf=firmware, gains={"pitch": true}))
    assert out.ok, out.error
    res = ex.tune_gains("pitch", keys=("kp", "kd"), budget=20, window=2.0, reference=ref,
                        elf=firmware, executor=pool, out_dir=tmp_path / "t", **QUIET)
    assert res.objective == "reference"
    for k in ("kp", "kd"):
        assert res.best["pitch"][k] == pytest.approx(true[k], rel=0.02)
    assert res.best["pitch"]["ki"] == true["ki"]
    assert res.best_cost < 0.1 * res.start_cost
