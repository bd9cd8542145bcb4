"""A run's step traces are read back where it flew (RunTask.traces), so a pool parses its logs in
parallel: what the worker read is exactly what reading the log gives, a column the log lacks
fails the metric that needs it with the log's own path (a cluster worker's temporary copy never
shows), and columns no one asked for are still read from the log."""

from dataclasses import replace

import numpy as np
import pytest

import fakeloop
from quadhil import experiments as ex
from quadhil.analysis.traces import RunTraces, load_trace
from quadhil.experiments.costs import step_columns, step_scenario
from quadhil.experiments.tasks import RunTask, execute_task


def task(tmp_path, name="run", **kw):
    return RunTask(name=name, scenario=step_scenario("pitch", None, 1.0, 0),
                   log_path=str(tmp_path / f"{name}.csv"), traces=step_columns("pitch"), **kw)


def test_the_pool_reads_back_what_the_log_holds(tmp_path):
    tasks = [replace(task(tmp_path, f"r{i}"), gains={"pitch": {"kp": 0.5 + i}})
             for i in range(3)]
    with ex.PoolExecutor(2) as pool:
        outcomes = ex.run_tasks(pool, tasks, fakeloop.fake_runner)
    for t, o in zip(tasks, outcomes):
        assert o.ok and isinstance(o.traces, RunTraces) and str(o.traces) == t.log_path
        for col in step_columns("pitch"):
            got, want = o.traces.column(col), load_trace(t.log_path, value_col=col)
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert ex.step_cost(o.log_or_traces(), "pitch") == ex.step_cost(t.log_path, "pitch")
    other = outcomes[0].traces.column("z_m")         # not asked for: read from the log
    assert np.array_equal(other[1], load_trace(tasks[0].log_path, value_col="z_m")[1])


def no_setpoint_runner(t, log_path):
    log_path.write_text("t_s,pitch_rad\n0.008,0\n0.016,0.1\n")
    return {}


def test_a_missing_column_names_the_callers_log_even_from_a_temporary_copy(tmp_path):
    out = execute_task(replace(task(tmp_path), ship=True), no_setpoint_runner)
    assert out.ok and out.csv_bytes
    with pytest.raises(ValueError) as e:
        ex.step_cost(out.log_or_traces(), "pitch")
    assert str(e.value).startswith(f"{tmp_path / 'run.csv'}: line 1: no column 'sp_pitch_rad'")


def test_a_failed_run_carries_no_traces(tmp_path):
    out = execute_task(replace(task(tmp_path), plant_params={"kx": 5.0}), fakeloop.broken_runner)
    assert not out.ok and out.traces is None and out.log_or_traces() == out.log
