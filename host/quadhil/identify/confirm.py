"""The closed-loop check of an identification: the firmware under the emulator flies the log's
scenario (from its sidecar, or the paper's step on an axis) once with the start parameters and
once with the identified ones, and each run's step trace is compared with the log's - the
paper's RMSE, R, O and f_med, before and after.

The emulated plant takes the body parameters (drag, mass, inertia); the rotor ones (tau, kt)
are checked by the open-loop replay only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from quadhil.analysis import metrics
from quadhil.experiments.costs import axis_trace, step_scenario
from quadhil.loop.lockstep import LockstepRun
from quadhil.scenario import Disturbances, Scenario, Setpoint
from quadhil.vehicle.params import PARAM_PATHS


@dataclass
class Confirmation:
    axis: str
    logs: dict[str, Path]                   # label -> run log
    comparisons: dict[str, object]          # label -> metrics.Comparison against the log

    @property
    def rows(self) -> list:
        """(trial, coefficient, Comparison) rows of the paper's table."""
        return [(label, "-", c) for label, c in self.comparisons.items()]


def scenario_from_sidecar(meta: dict) -> Scenario | None:
    """The scenario a lockstep run log was flown with, rebuilt from its sidecar; None when the
    sidecar does not hold one (a motion-capture log, a hil run)."""
    try:
        schedule = tuple((float(t), Setpoint(**sp)) for t, sp in meta["schedule"])
        d = dict(meta.get("disturbances") or {})
        for k in ("wind", "loadcell_bias"):
            if k in d:
                d[k] = tuple(d[k])
        return Scenario(name=str(meta.get("scenario", "flight")),
                        duration=float(meta["duration_s"]), schedule=schedule,
                        free_dof=str(meta.get("free_dof", "xyzrpy")),
                        disturbances=Disturbances(**d), seed=int(meta.get("seed", 0)),
                        step_axis=meta.get("step_axis"),
                        step_size=float(meta.get("step_size") or 0.0))
    except (KeyError, TypeError, ValueError):
        return None


def scenario_for(meta: dict, axis: str | None) -> Scenario | None:
    """The sidecar's scenario, else the paper's step on `axis`, else None."""
    sc = scenario_from_sidecar(meta)
    if sc is not None:
        return sc
    return step_scenario(axis, None, None, 0) if axis else None


def body_overrides(values: dict[str, float]) -> dict[str, float]:
    return {k: v for k, v in values.items() if k in PARAM_PATHS}


def confirm(log_csv: Path, meta: dict, scenario: Scenario, axis: str,
            runs: dict[str, dict[str, float]], out_dir: Path, elf: str) -> Confirmation:
    """Fly `scenario` once per runs[label] (parameter values), with the gains the log's sidecar
    records, and compare each with the log on `axis`."""
    gains = meta.get("gains") if isinstance(meta.get("gains"), dict) else None
    # Overshoot needs a step: the commanded final value when the scenario steps this axis.
    goal = getattr(scenario.setpoint_at(scenario.duration), axis) \
        if scenario.step_axis == axis else None
    logged = axis_trace(log_csv, axis)
    logs, comparisons = {}, {}
    for label, values in runs.items():
        path = out_dir / f"confirm-{label}.csv"
        LockstepRun(elf, scenario, path, plant_params=body_overrides(values), gains=gains).run()
        logs[label] = path
        comparisons[label] = metrics.compare(axis_trace(path, axis), logged, axis, target=goal)
    return Confirmation(axis, logs, comparisons)
