"""Experiments on the emulated closed loop:

- parameter sweeps (sweep.py): one closed-loop step run per value of a plant parameter,
  compared with a measured trace or with the run at the parameter's default value, tabulated
  like the paper's Tables 2-5 (trial, coefficient, RMSE, R, O, f_med);
- automatic gain tuning (tune.py, search.py): scipy.optimize over the gains of one or more
  loops, in sequence or jointly (cascade.py), each cost evaluation a closed-loop step run
  (costs.py) or the worst of a variation set (robust.py); its report (tune_report.py);
- reports of sweeps, tunings and runs (report.py, document.py);
- flight baselines that gate a change (baseline.py, baseline_report.py): metrics of a set of
  scenarios with tolerances, re-flown and judged by `quadhil check`;
- the runs themselves (tasks.py), serially, on a local process pool or on a Dask distributed
  cluster (executors.py), with identical results: every run is a deterministic lockstep run
  whose inputs are all in its RunTask, and every metric is computed afterwards, in the calling
  process, from the CSV logs (their step traces read back by the worker that flew them, so the
  parsing runs in parallel).

The package's names are importable from here, as the CLI does."""

import importlib

from quadhil import axes
from quadhil.board.gains import GAIN_KEYS, default_gains

# The loop a step on each axis exercises most directly, for callers that index by axis name.
AXIS_LOOP = {n: a.loop for n, a in axes.AXES.items()}

# Where each exported name lives, loaded on first use: pool and cluster workers import
# quadhil.experiments.tasks, and so this package, and need none of the metrics (scipy.signal),
# sweep, tuning and report modules that only the calling process uses.
_EXPORTS = {
    "costs": ("FAIL_COST", "OBJECTIVES", "axis_trace", "setpoint_trace", "step_cost",
              "step_scenario"),
    "errors": ("ExperimentError",),
    "executors": ("DaskExecutor", "PoolExecutor", "SerialExecutor", "make_executor",
                  "run_tasks"),
    "params": ("PARAM_AXIS", "SweepSpec", "check_param_name", "check_value", "fmt_value",
               "parse_param_overrides", "parse_sweep_spec", "plant_defaults"),
    "progress": ("Progress",),
    "report": ("build_report",),
    "sweep": ("SweepResult", "SweepRow", "run_sweep", "sweep_rows_equal_key"),
    "tasks": ("RunOutcome", "RunTask", "check_elf", "execute_task", "lockstep_runner",
              "materialize"),
    "tune": ("METHODS", "TUNE_BOUNDS", "TUNE_KEYS", "tune_gains"),
    "tune_report": ("StageResult", "TuneResult"),
    "robust": ("VARIATIONS", "Flight"),
    "cascade": ("STRATEGIES",),
}
_HOME = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = ["AXIS_LOOP", "GAIN_KEYS", "default_gains", *_HOME]


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value
