"""One closed-loop run of an experiment: the task that holds all its inputs, its outcome, and
running it in whatever process (local or a cluster worker) it lands in.

A "runner" is a top-level (picklable) function runner(task, log_path) -> dict that writes the
run's CSV log (and JSON sidecar) at log_path; the default, lockstep_runner, flies the firmware ELF
under the emulator. Tests inject a model of the loop instead."""

from __future__ import annotations

import json
import os
import shutil
import socket
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from quadhil import protocol
from quadhil.analysis.traces import RunTraces
from quadhil.board.image import BoardImage
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import firmware_elf
from quadhil.scenario import Scenario

STEP_PERIOD_S = protocol.load().step_period_s       # one closed-loop step, the HIL state period


@dataclass(frozen=True)
class RunTask:
    """Everything a run depends on. Equal tasks give byte-identical CSV logs wherever they run."""
    name: str
    scenario: Scenario
    log_path: str                   # where the caller wants the CSV (sidecar next to it)
    elf: str | None = None
    plant_params: dict = field(default_factory=dict)
    gains: dict = field(default_factory=dict)       # loop name -> {kp, ki, kd, i_limit, out_limit}
    board: BoardImage | None = None  # the emulated board's EEPROM image (None: factory)
    meta: dict = field(default_factory=dict)        # added to the sidecar as "experiment"
    dt: float = STEP_PERIOD_S
    telemetry_hz: float = 25.0
    ship: bool = False              # write to a worker-local temp dir and return the bytes
    elf_bytes: bytes | None = None  # the ELF, for workers that do not share the file system
    # Log columns the worker reads back after a run that succeeded (outcome.traces), so the
    # parsing the caller's metrics need happens in parallel
    traces: tuple[str, ...] = ()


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
    traces: RunTraces | None = None     # the task's traces columns

    def log_or_traces(self):
        """What the metrics read: the traces read where the run flew, else the log's path."""
        return self.traces if self.traces is not None else self.log

    @property
    def ok(self) -> bool:
        return self.error is None


def check_elf(elf) -> str:
    """The firmware ELF to fly (default: the PlatformIO build output), which must exist."""
    return str(firmware_elf(elf).resolve())


def task_elf(elf, runner) -> str | None:
    """The ELF a batch's tasks carry: checked when the firmware flies (no runner given); a
    model of the loop may have none."""
    if runner is None:
        return check_elf(elf)
    return str(Path(elf).resolve()) if elf else None


def lockstep_runner(task: RunTask, log_path: Path) -> dict:
    """The real thing: the firmware ELF under simavr, in lockstep with the plant."""
    run = LockstepRun(task.elf, task.scenario, log_path, dt=task.dt,
                      telemetry_hz=task.telemetry_hz, plant_params=dict(task.plant_params),
                      gains={k: dict(v) for k, v in task.gains.items()} or None,
                      board=task.board)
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
            _annotate_sidecar(sidecar, task, error)
        traces = RunTraces.of(log_path, task.traces, shown_as=task.log_path) \
            if task.traces and error is None and log_path.exists() else None
        out = RunOutcome(task.name, task.log_path, error, time.perf_counter() - t0, info,
                         f"{socket.gethostname()}:{os.getpid()}", traces=traces)
        if tmp is not None:
            out.csv_bytes = log_path.read_bytes() if log_path.exists() else None
            out.sidecar_text = sidecar.read_text() if sidecar.exists() else None
        return out
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _annotate_sidecar(sidecar: Path, task: RunTask, error: str | None) -> None:
    """The run's sidecar names the task and its experiment, and the ELF as the caller knows it
    (not a worker's temporary copy)."""
    meta = json.loads(sidecar.read_text())
    meta.update(name=task.name, experiment=task.meta, plant_overrides=dict(task.plant_params))
    if task.elf and "firmware" in meta:
        meta["firmware"] = str(task.elf)
    if error:
        meta["error"] = error
    sidecar.write_text(json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n")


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
