"""Parameter sweeps: one closed-loop step run per value of a plant parameter, compared with a
measured trace, a previous run log or the run at the parameter's default value, and tabulated
like the paper's Tables 2-5 (trial, coefficient, RMSE, R, O, f_med)."""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass
from pathlib import Path

from quadhil import axes
from quadhil.analysis import metrics
from quadhil.analysis.sweep_table import sweep_table
from quadhil.board import gain_file
from quadhil.experiments import interrupted
from quadhil.experiments.costs import (axis_trace, check_axis, setpoint_trace, step_columns,
                                      step_scenario)
from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.executors import open_batch, run_tasks
from quadhil.experiments.params import (PARAM_AXIS, SweepSpec, fmt_value, parse_param_overrides,
                                        plant_defaults)
from quadhil.experiments.tasks import STEP_PERIOD_S, RunTask, task_elf
from quadhil.scenario import Scenario
from quadhil.vehicle.plant import make_plant

SWEEP_CSV_COLUMNS = ["trial", "parameter", "value", "rmse", "rmse_unit", "rmse_display",
                     "display_unit", "r", "overshoot_pct", "fmed_hz", "onset_s", "ref_onset_s",
                     "duration_s", "best", "log", "error"]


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


@dataclass
class SweepPlan:
    """A checked sweep: tasks[i] flies spec.values[i] as trials[i]; without a given reference
    the default run (one of them, or one more task at the end) is tasks[default_index]."""
    spec: SweepSpec
    axis: str
    out_dir: Path
    scenario: Scenario
    fixed: dict
    tasks: list[RunTask]
    trials: list[str]
    default_index: int | None
    default_values: dict[str, float]
    reference: Path | None          # a measured trace or previous run log (--reference)
    ref_column: str | None
    ref_trace: tuple | None


@dataclass
class _Reference:
    label: str                      # the reference line of the table
    note: str                       # what the rows are compared with, for the reader
    log: str | None
    trace: tuple


def run_sweep(spec: SweepSpec, axis: str | None = None, out_dir=None, reference=None,
              ref_column: str | None = None, fixed: dict | None = None, size: float | None = None,
              window: float | None = None, seed: int = 0, elf=None, executor=None, runner=None,
              progress: bool = True, plot: bool = True, dt: float = STEP_PERIOD_S,
              report=None, disturbances=None, board=None) -> SweepResult:
    """One closed-loop step run per value of spec, compared with `reference` (a measured trace
    CSV in the log's SI units, or a previous run log) or, without one, with the run at the
    parameter's default value. Writes per-run logs, sweep.csv, sweep.md, sweep.json and
    overlay.png into out_dir. board: the emulated board every run flies (default: factory).

    executor: an executor, or a callable making one once the inputs are checked (it is then
    closed at the end); default a local pool on all cores. report(line) gets a header line."""
    t_start = time.perf_counter()
    plan = _plan_sweep(spec, axis, out_dir, reference, ref_column, fixed, size, window, seed,
                       elf, runner, dt, disturbances, board)
    try:
        outcomes, described = _fly_sweep(plan, executor, runner, progress, report)
    except KeyboardInterrupt as e:
        interrupted.write(plan.out_dir / "sweep.json", e, plan.tasks, kind="sweep",
                          parameter=plan.spec.label, values=list(plan.spec.values),
                          axis=plan.axis)
        raise
    result = _evaluate_sweep(plan, outcomes, described, plot, t_start)
    _write_sweep_files(result, plan)
    return result


def sweep_rows_equal_key(res: SweepResult) -> list[dict]:
    """The metric rows of a sweep, for comparing two executions (no paths, no timings)."""
    return [{"trial": r.trial, "value": r.value, "error": r.error,
             "comparison": r.comparison.to_row() if r.comparison else None} for r in res.rows]


# --- plan ------------------------------------------------------------------------------------

def _plan_sweep(spec, axis, out_dir, reference, ref_column, fixed, size, window, seed, elf,
                runner, dt, disturbances, board) -> SweepPlan:
    """Every input checked before anything flies; a bad value names its item."""
    axis = check_axis(axis or PARAM_AXIS[spec.names[0]]).name
    fixed = parse_param_overrides(fixed or {})
    clash = set(fixed) & set(spec.names)
    if clash:
        raise ExperimentError(f"--param {', '.join(sorted(clash))} is the swept parameter")
    out_dir = Path(out_dir or Path("runs") / f"sweep-{spec.label}")
    elf = task_elf(elf, runner)
    scenario = step_scenario(axis, size, window, seed, disturbances=disturbances)
    defaults = plant_defaults()
    reference = Path(reference) if reference is not None else None
    ref_trace = _load_reference(reference, ref_column, axis)
    _preflight(scenario, dt, fixed, spec)
    plan = SweepPlan(spec, axis, out_dir, scenario, fixed, [], [], None,
                     {n: defaults[n] for n in spec.names}, reference, ref_column, ref_trace)
    # Workers need not share this process's working directory: logs go to absolute paths.
    _add_tasks(plan, out_dir.resolve(), elf, dt, board)
    return plan


def _load_reference(reference: Path | None, ref_column: str | None, axis: str):
    if reference is None:
        return None
    try:
        return metrics.load_trace(reference, value_col=ref_column, axis=axis)
    except (OSError, ValueError) as e:
        raise ExperimentError(f"--reference: {e}") from None


def _preflight(scenario: Scenario, dt: float, fixed: dict, spec: SweepSpec) -> None:
    """The physics core's own validation of every plant the sweep will build."""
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


def _add_tasks(plan: SweepPlan, out_abs: Path, elf: str | None, dt: float, board) -> None:
    """One task per value, then the default run if the reference is the default value and no
    value is it."""
    spec, label = plan.spec, plan.spec.label
    common = {"parameter": label, "names": list(spec.names), "axis": plan.axis}
    for i, v in enumerate(spec.values, 1):
        trial = f"HIL Sim #{i}"
        plan.trials.append(trial)
        plan.tasks.append(RunTask(
            name=f"{label}={fmt_value(v)}", scenario=plan.scenario,
            log_path=str(out_abs / f"{label}-{fmt_value(v)}.csv"), elf=elf,
            plant_params={**plan.fixed, **spec.overrides(v)}, dt=dt, board=board,
            traces=step_columns(plan.axis),
            meta={"kind": "sweep", **common, "value": v, "trial": trial}))
    if plan.ref_trace is not None:
        return
    defaults = plan.default_values
    same = [i for i, v in enumerate(spec.values) if all(v == defaults[n] for n in spec.names)]
    if same:
        plan.default_index = same[0]
        return
    plan.tasks.append(RunTask(
        name=f"{label}=default", scenario=plan.scenario,
        log_path=str(out_abs / f"{label}-default.csv"), elf=elf, plant_params=dict(plan.fixed),
        dt=dt, board=board, traces=step_columns(plan.axis),
        meta={"kind": "sweep-reference", **common, "value": defaults[spec.names[0]]}))
    plan.default_index = len(plan.tasks) - 1


# --- fly -------------------------------------------------------------------------------------

def _fly_sweep(plan: SweepPlan, executor, runner, progress, report) -> tuple[list, str]:
    """(the outcomes in task order, the executor's description)."""
    spec = plan.spec
    header = (f"sweep {spec.label} = {', '.join(spec.texts)} on the {plan.axis} step: "
              f"{len(plan.tasks)} runs")
    with open_batch(executor, len(plan.tasks), f"sweep {spec.label}", progress, report,
                    header) as (ex, bar):
        return run_tasks(ex, plan.tasks, runner, bar), ex.describe()


# --- evaluate --------------------------------------------------------------------------------

def _evaluate_sweep(plan: SweepPlan, outcomes, described: str, plot: bool,
                    t_start: float) -> SweepResult:
    """Each trial compared with the reference, the paper-style table and overlay.png; a run,
    comparison or plot that failed is listed, not raised."""
    failures = [f"{t.name}: {o.error}" for t, o in zip(plan.tasks, outcomes) if not o.ok]
    ref = _given_reference(plan) if plan.ref_trace is not None \
        else _default_reference(plan, outcomes)
    rows = _compare_trials(plan, outcomes, ref, failures)
    text, markdown = _tables(rows, ref.label)
    out = plan.out_dir
    out.mkdir(parents=True, exist_ok=True)
    plot_path = _plot_sweep(plan, rows, failures) if plot else None
    return SweepResult(plan.spec, plan.axis, out, rows, ref.label, ref.note, ref.log, text,
                       markdown, out / "sweep.csv", out / "sweep.md", out / "sweep.json",
                       plot_path, failures, time.perf_counter() - t_start, described,
                       len(plan.tasks))


def _compare_trials(plan: SweepPlan, outcomes, ref: _Reference,
                    failures: list[str]) -> list[SweepRow]:
    """One row per trial; the default run is the reference, not a trial."""
    rows = []
    for i, (task, outcome) in enumerate(zip(plan.tasks[:len(plan.trials)], outcomes)):
        if i == plan.default_index:
            continue
        row = SweepRow(plan.trials[i], plan.spec.values[i], task.log_path, None, outcome.error)
        if outcome.ok:
            try:
                log = outcome.log_or_traces()
                target = float(setpoint_trace(log, plan.axis)[1][-1])
                row.comparison = metrics.compare(axis_trace(log, plan.axis),
                                                 ref.trace, plan.axis, target=target)
            except ValueError as e:
                row.error = f"metrics: {e}"
                failures.append(f"{task.name}: metrics: {e}")
        rows.append(row)
    return rows


def _given_reference(plan: SweepPlan) -> _Reference:
    meta = _sidecar(plan.reference)
    kind = "run" if "scenario" in meta else "measured"
    label = f"{'Reference run' if kind == 'run' else 'Measured'} ({plan.reference.stem})"
    note = f"Reference: {kind} trace {plan.reference}" + \
        (f" (column {plan.ref_column})" if plan.ref_column else "") + "."
    return _Reference(label, note, str(plan.reference), plan.ref_trace)


def _default_reference(plan: SweepPlan, outcomes) -> _Reference:
    spec, i = plan.spec, plan.default_index
    task, outcome = plan.tasks[i], outcomes[i]
    dv = ", ".join(f"{n} = {fmt_value(plan.default_values[n])}" for n in spec.names)
    if not outcome.ok:
        raise ExperimentError(f"the reference run at the default {dv} failed: {outcome.error}")
    trace = axis_trace(outcome.log_or_traces(), plan.axis)
    where = f"{plan.trials[i]}, " if i < len(plan.trials) else ""
    label = f"Default {spec.label}={fmt_value(plan.default_values[spec.names[0]])}"
    note = (f"No --reference given: each run is compared with the run at the default "
            f"{dv} ({where}{Path(task.log_path).name}), so RMSE and R measure the "
            f"distance from the default model and the best row is the one closest to it.")
    return _Reference(label, note, task.log_path, trace)


def _sidecar(csv_path) -> dict:
    p = Path(csv_path).with_suffix(".json")
    try:
        return json.loads(p.read_text()) if p.exists() else {}
    except (OSError, json.JSONDecodeError):
        return {}


def _tables(rows: list[SweepRow], ref_label: str) -> tuple[str, str]:
    """The paper-style table as text and as Markdown."""
    table_rows = [(r.trial, r.value, r.comparison) for r in rows if r.comparison is not None]
    if not table_rows:
        return ("(no run gave a comparison)\n",) * 2
    return tuple(sweep_table(table_rows, markdown=md, reference_label=ref_label)
                 for md in (False, True))


def _plot_sweep(plan: SweepPlan, rows: list[SweepRow], failures: list[str]) -> Path | None:
    """overlay.png of the compared runs (and the default run when it is the reference); a plot
    that cannot be drawn is a failure, not an error."""
    label = plan.spec.label
    runs = [(f"{label}={fmt_value(r.value)}", r.log) for r in rows if r.comparison is not None]
    if not runs:
        return None
    if plan.reference is None:
        d = plan.tasks[plan.default_index]
        runs.insert(0, (f"{label}={fmt_value(d.meta['value'])} (default, reference)",
                        d.log_path))
    from quadhil.analysis.plot import overlay_plot      # matplotlib: only when plotting
    try:
        return overlay_plot(runs, plan.axis, plan.out_dir / "overlay.png",
                            reference=plan.reference, title=f"{plan.axis} step, {label} sweep")
    except (ValueError, OSError) as e:
        failures.append(f"overlay plot: {e}")
        return None


# --- write -----------------------------------------------------------------------------------

def _write_sweep_files(res: SweepResult, plan: SweepPlan) -> None:
    _write_sweep_csv(res)
    _write_sweep_markdown(res)
    _write_sweep_manifest(res, plan.scenario, plan.fixed)
    _write_sweep_gains(res)


def _write_sweep_gains(res: SweepResult) -> None:
    """gains.json: the gains every run flew (read back from the board), as a gain file."""
    flown = next((g for r in res.rows if (g := _sidecar(r.log).get("gains"))), None)
    if flown:
        gain_file.write(res.out_dir / "gains.json", flown, {"sweep": res.spec.label})


def _write_sweep_csv(res: SweepResult) -> None:
    """The table at full precision: one row per trial, then the reference's own metrics."""
    ax = axes.get(res.axis)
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
                        repr(c.rmse * ax.scale), ax.unit, repr(c.r), repr(c.overshoot_a_pct),
                        repr(c.fmed_a_hz), repr(c.onset_a_s), repr(c.onset_b_s),
                        repr(c.duration_s), int(r is best), r.log, ""])
        ref = next((r.comparison for r in res.rows if r.comparison is not None), None)
        if ref is not None:
            w.writerow([res.reference_label, res.spec.label, "", "", "", "", "", "",
                        repr(ref.overshoot_b_pct), repr(ref.fmed_b_hz), "", repr(ref.onset_b_s),
                        "", 0, res.reference_log or "", ""])


def _write_sweep_markdown(res: SweepResult) -> None:
    md = [f"# {res.axis} step: {res.spec.label} sweep", "",
          res.reference_note, "",
          res.table_markdown.rstrip(), ""]
    if res.plot_path:
        md += [f"![{res.axis} step, {res.spec.label} sweep]({res.plot_path.name})", ""]
    if res.failures:
        md += ["Failures:", ""] + [f"- {f}" for f in res.failures] + [""]
    res.markdown_path.write_text("\n".join(md))


def _write_sweep_manifest(res: SweepResult, scenario: Scenario, fixed: dict) -> None:
    """sweep.json, what `quadhil report` reads; logs as file names within the folder."""
    folder = res.out_dir.resolve()
    best = res.best
    manifest = {
        "kind": "sweep", "parameter": res.spec.label, "names": list(res.spec.names),
        "values": list(res.spec.values), "axis": res.axis,
        "step_size": scenario.step_size, "duration_s": scenario.duration, "seed": scenario.seed,
        "fixed_params": fixed, "reference_label": res.reference_label,
        "reference_note": res.reference_note,
        "reference_log": _relative(res.reference_log, folder),
        "rows": [r.to_dict(folder) for r in res.rows],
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
