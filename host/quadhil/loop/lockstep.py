"""The emulated closed loop, in deterministic lockstep: the firmware ELF under the emulator (the
board link), the simulated plant with its virtual load cell (the vehicle), and step-count time
(the clock), wired into the ClosedLoop core.

The host owns time: no wall clock and no threads decide anything, so equal inputs give
byte-identical logs. Before the flight the firmware boots with the resting state streaming,
the gain overrides and configuration are applied and read back, it arms, and the rotors spool
up with the body held on the stand; the flight starts when the vehicle is let go (t = 0)."""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quadhil import __version__, protocol
from quadhil.board import config, gains as board_gains
from quadhil.board.image import BoardImage, factory
from quadhil.emulator import Emulator
from quadhil.loop import runlog
from quadhil.loop.clocks import LockstepClock
from quadhil.loop.core import ClosedLoop, RunError
from quadhil.loop.hil_frame import HilFrameEncoder
from quadhil.loop.links import EmulatorLink
from quadhil.loop.native import NativeSteps, general_path_reason
from quadhil.loop.setup import SetupSession
from quadhil.loop.viewer import ViewerLink
from quadhil.pio import firmware_elf
from quadhil.scenario import Scenario
from quadhil.vehicle.plant import make_plant, plant_meta
from quadhil.vehicle.sensors import BaroModel, ImuModel
from quadhil.errors import InputError

SPOOL_S = 0.5           # after arming the vehicle stays clamped while the rotors spin up
ARM_MODES = ("host", "none")    # QH_ARM from the runner, or none (the pilot arms by RC)

__all__ = ["LockstepRun", "RunError", "RunResult", "SPOOL_S"]


@dataclass
class RunResult:
    log: Path
    steps: int
    sim_s: float
    wall_s: float
    breakdown: dict[str, float]     # wall seconds per part of the step
    emulator: dict
    final_state: np.ndarray
    telemetry: dict = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class LockstepRun:
    def __init__(self, elf: str | Path, scenario: Scenario, log_path: str | Path,
                 dt: float | None = None, telemetry_hz: float = 25.0,
                 plant_params: dict | None = None, board: BoardImage | None = None,
                 gains: dict[str, dict] | None = None, progress=None, live=None,
                 pace: float | None = None, on_step=None, imu: ImuModel | None = None,
                 rc_schedule=None, source: str | None = None,
                 setpoint_source: str | None = None, arm: str = "host",
                 baro: BaroModel | None = None, with_baro: bool = True,
                 native: bool = True) -> None:
        """dt: the step (default the HIL period). board: the emulated board's EEPROM image and
        gain file (default: factory); the run flies a copy, the image is never modified. gains:
        loop -> gains written at boot on top of the board's (partial: the rest from the
        firmware defaults). source / setpoint_source (protocol enums;
        None: leave the board's config alone): set with QH_SET_CONFIG during boot and verified
        by a QH_CONFIG read-back; source mocap or onboard needs the MPU-6050 (imu, default
        ImuModel()); the MS5611 comes with it (baro, default BaroModel seeded by the scenario's
        seed) unless with_baro is False (a board without one). arm "host": the runner arms with
        QH_ARM after boot; "none": it does not
        (the rc_schedule's sticks or AUX1 arm). rc_schedule: t -> 8 RC pulses [us], or None
        for signal lost; t = 0 before the flight. on_step(run) is called after every step.
        native: fly the steps in native code when no step needs a Python hook (loop/native.py;
        False: always the general path, which writes the same log)."""
        self.elf = firmware_elf(elf)
        self.sc = scenario
        self.proto = protocol.load()
        self.dt = self.proto.step_period_s if dt is None else dt
        config.check_choice("source", source)
        config.check_choice("setpoint_source", setpoint_source)
        if arm not in ARM_MODES:
            raise InputError(f"arm must be one of {ARM_MODES}, got {arm!r}")
        if source in ("mocap", "onboard") and imu is None:
            imu = ImuModel()
        self.source, self.setpoint_source, self.arm = source, setpoint_source, arm
        self.board = board or factory()
        self.overrides = self._complete({**self.board.gains, **(gains or {})})
        self._eeprom_dir = None
        eeprom = None
        if self.board.eeprom is not None:
            self._eeprom_dir = Path(tempfile.mkdtemp(prefix="quadhil-eeprom-"))
            eeprom = self._eeprom_dir / "eeprom.bin"
            eeprom.write_bytes(self.board.eeprom)
        if imu is None or not with_baro:
            baro = None
        elif baro is None:
            baro = BaroModel(seed=scenario.seed)
        self.emu = Emulator(str(self.elf), eeprom_path=str(eeprom) if eeprom else None,
                            mpu6050=imu is not None, ms5611=baro is not None)
        self.imu = imu                  # the board's MPU-6050, fed from the plant every step
        self.baro = baro                # its MS5611, likewise
        self.rc_schedule = rc_schedule
        self.plant = make_plant(scenario, self.dt, plant_params or {})
        self.encoder = HilFrameEncoder()
        self.rng = np.random.default_rng(scenario.seed)
        jitter = round(scenario.disturbances.jitter * self.emu.frequency)
        self.link = EmulatorLink(self.emu, round(self.dt * self.emu.frequency),
                                 self._onboard_inputs, self.rng, jitter)
        self.clock = LockstepClock(self.dt, pace)
        self.general_path_reason = "native off" if not native else general_path_reason(
            live=live, on_step=on_step, pace=pace, rc_schedule=rc_schedule,
            disturbances=scenario.disturbances, jitter_cycles=jitter, probe=scenario.probe)
        self.log = runlog.RunLog(log_path, self._meta(plant_params or {}))
        try:
            self.viewer = ViewerLink(live, self.link.matcher, self.log, self.encoder,
                                     scenario.setpoint_at(0.0)) if live is not None else None
            self.loop = ClosedLoop(link=self.link, vehicle=self.plant, clock=self.clock,
                                   scenario=scenario, log=self.log, encoder=self.encoder,
                                   dt=self.dt, telemetry_every=max(1, round(
                                       1.0 / (telemetry_hz * self.dt))),
                                   rng=self.rng, viewer=self.viewer, progress=progress,
                                   on_step=(lambda: on_step(self)) if on_step else None,
                                   native=None if self.general_path_reason else
                                   NativeSteps(self.link, self.plant, self.imu, self.baro))
        except BaseException as e:      # a signal here: the log is closed and marked
            self.log.close(e)
            self.emu.close()
            raise

    def _complete(self, overrides: dict[str, dict]) -> dict[str, dict]:
        """Partial gain overrides completed with the protocol's defaults: QH_SET_GAINS sets
        all five gains of a loop."""
        out = {}
        for name, g in overrides.items():
            lp = self.proto.loops[self.proto.loop_index(name)]
            unknown = set(g) - set(board_gains.GAIN_KEYS)
            if unknown:
                raise InputError(f"unknown gain(s) {sorted(unknown)} for loop {name}")
            out[name] = {k: float(g.get(k, lp[k])) for k in board_gains.GAIN_KEYS}
        return out

    def _meta(self, plant_params: dict) -> dict:
        return {"kind": "lockstep", "scenario": self.sc.name, "step_axis": self.sc.step_axis,
                "step_size": self.sc.step_size, "duration_s": self.sc.duration,
                "schedule": [[t, vars(sp)] for t, sp in self.sc.schedule],
                "free_dof": self.sc.free_dof, "disturbances": vars(self.sc.disturbances),
                "probe": vars(self.sc.probe) if self.sc.probe else None,
                "seed": self.sc.seed, "dt_s": self.dt, "firmware": str(self.elf),
                "firmware_sha256": file_sha256(self.elf), "plant": plant_meta(self.plant),
                "gain_overrides": self.overrides, "gains_source": self.board.describe(),
                "imu": self.imu.meta() if self.imu else None,
                "baro": self.baro.meta() if self.baro else None,
                "rc_schedule": self.rc_schedule is not None,
                "source": self.source, "setpoint_source": self.setpoint_source, "arm": self.arm,
                "quadhil_version": __version__, "numpy_version": np.__version__}

    def _onboard_inputs(self, t: float) -> None:
        """The board's own sensors for the coming step: the MPU-6050 sample from the plant
        state (on the stand only gravity acts), the MS5611's pressure at its altitude and the
        RC receiver's pulses at t."""
        if self.imu:
            gyro, acc = self.imu.from_state(self.plant.plant.state, self.plant.resting)
            self.emu.mpu6050_set(gyro, acc, self.imu.temp_c)
        if self.baro:
            self.emu.ms5611_set(self.baro.measure(self.plant.plant.state["pos"][2]),
                                self.baro.temp_c)
        if self.rc_schedule:
            channels = self.rc_schedule(t)
            if channels is not None:
                self.emu.set_rc(channels)
            self.emu.rc_enable(channels is not None)

    def _set_up(self) -> None:
        rest = self.plant.state
        session = SetupSession(self.link, self.clock, self.dt, lambda: self.encoder.encode(rest))
        self.log.meta["gains"] = session.boot(self.overrides)
        if self.source is not None or self.setpoint_source is not None:
            before, after = session.configure(self.source, self.setpoint_source)
            self.log.meta.update(config_before=before, config=after)
        self.log.write_sidecar()
        if self.arm == "host":
            session.arm(self.sc.schedule[0][1].msp())
        self._spool_up(rest)

    def _spool_up(self, rest: np.ndarray) -> None:
        """Armed on the stand: the rotors follow the firmware's commands while the body is held
        at rest, then released at t = 0 (the paper's runs start when the vehicle is let go)."""
        for _ in range(round(SPOOL_S / self.dt)):
            motors = self.link.exchange(self.encoder.encode(rest))
            self.plant.step(motors, self.dt)
            self.plant.plant.body.reset()

    def run(self) -> RunResult:
        n = round(self.sc.duration / self.dt)
        error = None                # what stopped the run, for the sidecar
        try:
            self._set_up()
            final = self.loop.run(n)
        except BaseException as e:
            error = e
            raise
        finally:
            wall = self.clock.wall_s
            stats = self.emu.stats()
            try:
                self.log.close(error, emulator=stats, wall_s=wall)
            finally:                    # a record that cannot be written stops nothing else
                if self.viewer:
                    self.viewer.close()
                self.emu.close()
                if self._eeprom_dir:
                    shutil.rmtree(self._eeprom_dir, ignore_errors=True)
        loop = self.loop
        return RunResult(self.log.path, n, n * self.dt, wall,
                         {"emulator": loop.board_s, "dynamics": loop.vehicle_s,
                          "python": wall - loop.board_s - loop.vehicle_s}, stats, final,
                         self.link.matcher.latest or {})
