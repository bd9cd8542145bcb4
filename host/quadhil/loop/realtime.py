"""The real-time HIL loop, the paper's: a real board (or the free-running emulator) on a serial
URL as the board link, a real load cell feeding the 6-DOF rigid body as the vehicle, and the wall
clock at the HIL rate, wired into the ClosedLoop core.

Safety: the host arms only after a stable tare; on any exception, Ctrl-C or a lost load-cell
stream it disarms and stops the HIL stream, and the firmware's link-loss failsafe covers the
rest."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadhil import protocol
from quadhil.board.client import MspClient
from quadhil.board.gains import read_gains
from quadhil.board.msp import ErrorFrame, request_frame
from quadhil.loop import runlog
from quadhil.loop.clocks import WallClock
from quadhil.loop.core import ClosedLoop, RunError
from quadhil.loop.hil_frame import HilFrameEncoder
from quadhil.loop.links import SerialLink
from quadhil.loop.lockstep import SPOOL_S
from quadhil.loop.setup import SetupSession
from quadhil.loop.viewer import ViewerLink
from quadhil.scenario import Scenario
from quadhil.vehicle import loadcell
from quadhil.vehicle.rig import LoadCellLost, LoadCellRig

PRE_ARM_S = 0.2         # a fresh state stream before arming


class HilError(RunError):
    pass


@dataclass
class RealtimeResult:
    log: Path
    steps: int
    overruns: int                   # cycles whose work took longer than the period
    jitter_us: dict                 # start-time error vs schedule: mean, p99, max
    telemetry: dict


class RealtimeRun:
    def __init__(self, client: MspClient, source: loadcell.LoadCellSource,
                 scenario: Scenario, log_path: str | Path, rate_hz: float | None = None,
                 tare_samples: int = 100, tare_max_std: float = 0.2,
                 telemetry_hz: float = 10.0, progress=None, live=None,
                 confirm=None, record: dict | None = None) -> None:
        """record: what the caller knows of the rig for the run's sidecar (the load cell's
        spec, units and calibration); the run adds the board, its gains and the tare."""
        self.proto = protocol.load()
        self.c = client
        self.source = source
        self.sc = scenario
        self.period = 1.0 / (rate_hz or self.proto.raw["link"]["hil_rate_hz"])
        self.tare_samples = tare_samples
        self.tare_max_std = tare_max_std
        self.tele_every = max(1, round(1.0 / (telemetry_hz * self.period)))
        self.encoder = HilFrameEncoder()
        self.link = SerialLink(client)
        self.progress = progress
        self.live = live
        self.log_path = Path(log_path)
        self.confirm = confirm      # confirm(target name) before arming; raises to refuse
        self.record = dict(record or {})

    def _check_target(self) -> dict:
        ident = self.c.request("IDENT")
        want = self.proto.board["multitype"]
        if ident["multitype"] != want:
            raise HilError(f"{self.c.t.name}: multitype {ident['multitype']} is not QUADP "
                           f"({want})")
        try:
            return self.c.request("QH_BOARD_INFO")
        except ErrorFrame:
            raise HilError(f"{self.c.t.name}: a MultiWii board, but not running the quadhil "
                           "firmware (QH_BOARD_INFO refused)") from None

    def _tare(self) -> loadcell.TaredSource:
        t = loadcell.tare(self.source, n=self.tare_samples, timeout=5.0)
        self.record.setdefault("loadcell", {})["tare"] = {
            "offset_N_Nm": np.round(t.offset, 6).tolist(), "std_N_Nm": np.round(t.std, 6).tolist(),
            "samples": t.n}
        if np.max(t.std) > self.tare_max_std:
            raise HilError(f"load cell not at rest (std {np.round(t.std, 3).tolist()} > "
                           f"{self.tare_max_std}): will not arm")
        return loadcell.TaredSource(self.source, t)

    def run(self) -> RealtimeResult:
        info = self._check_target()
        gains = read_gains(self.c)                 # what the board flies, for the record
        rig = LoadCellRig(self._tare(), self.sc.free_dof,
                          check_stale=not isinstance(self.source, loadcell.ReplaySource))
        if self.confirm:
            self.confirm(self.c.t.name)
        n = round(self.sc.duration / self.period)
        clock = WallClock(self.period, n)
        error = log = viewer = None     # what stopped the run, for the sidecar; what to close
        try:
            with runlog.signals_deferred():     # a signal as the log opens lands once it is kept
                self.log = log = runlog.RunLog(self.log_path, {
                    "kind": "realtime", "target": self.c.t.name, "scenario": self.sc.name,
                    "board": info, "step_axis": self.sc.step_axis, "free_dof": self.sc.free_dof,
                    "period_s": self.period, "gains": gains,
                    "gains_source": {"kind": "board", "path": self.c.t.name, "sha256": None},
                    "schedule": [[t, vars(sp)] for t, sp in self.sc.schedule],
                    "duration_s": self.sc.duration, "step_size": self.sc.step_size,
                    **self.record})
            viewer = ViewerLink(self.live, self.link.matcher, log, self.encoder,
                                self.sc.setpoint_at(0.0)) if self.live is not None else None
            loop = ClosedLoop(link=self.link, vehicle=rig, clock=clock, scenario=self.sc,
                              log=log, encoder=self.encoder, dt=self.period,
                              telemetry_every=self.tele_every,
                              rng=np.random.default_rng(self.sc.seed), viewer=viewer,
                              progress=self.progress)
            rest = rig.state
            session = SetupSession(self.link, clock, self.period,
                                   lambda: self.encoder.encode(rest))
            session.stream(round(PRE_ARM_S / self.period))
            session.arm(self.sc.schedule[0][1].msp())
            session.stream(round(SPOOL_S / self.period))    # rotors spin up, body held
            loop.run(n)
        except LoadCellLost as e:
            error = HilError(str(e))
            raise error from None
        except BaseException as e:
            error = e
            raise
        finally:
            self._disarm()
            if log is not None:
                log.close(error, overruns=clock.overruns, jitter_us=clock.jitter_us())
            if viewer:
                viewer.close()
        return RealtimeResult(log.path, n, clock.overruns, clock.jitter_us(),
                              self.link.matcher.latest or {})

    def _disarm(self) -> None:
        """Best effort, several times: the link may be what failed."""
        for _ in range(3):
            try:
                self.c.t.write(request_frame("QH_ARM", {"arm": 0}))
            except Exception:
                pass
            time.sleep(0.01)
