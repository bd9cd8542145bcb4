"""The real-time HIL loop: a real board (or the free-running emulator) on a serial URL, a real
load-cell source, and the 6-DOF dynamics integrated on the host at 125 Hz (the paper's loop).

Safety: the host arms only after a stable tare; on any exception, Ctrl-C or a lost load-cell
stream it disarms and stops the telemetry, and the firmware's link-loss failsafe covers the
rest."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadhil import _dynamics, protocol, state
from quadhil.vehicle import loadcell
from quadhil.board import msp
from quadhil.loop import runlog
from quadhil.loop.hil_frame import HilFrameEncoder
from quadhil.loop.live_io import LiveIO
from quadhil.loop.lockstep import SPOOL_S, TelemetryReader, telemetry_row
from quadhil.vehicle.plant import DOF_LETTERS
from quadhil.scenario import Scenario

STALE_S = 0.05          # a load-cell reading older than this means the stream is lost


class HilError(RuntimeError):
    pass


@dataclass
class RealtimeResult:
    log: Path
    steps: int
    overruns: int                   # cycles whose work took longer than the period
    jitter_us: dict                 # start-time error vs schedule: mean, p99, max
    telemetry: dict


class RealtimeRun:
    def __init__(self, client: msp.MspClient, source: loadcell.LoadCellSource,
                 scenario: Scenario, log_path: str | Path, rate_hz: float = 125.0,
                 tare_samples: int = 100, tare_max_std: float = 0.2,
                 telemetry_hz: float = 10.0, progress=None, live=None) -> None:
        self.c = client
        self.source = source
        self.sc = scenario
        self.period = 1.0 / rate_hz
        self.tare_samples = tare_samples
        self.tare_max_std = tare_max_std
        self.tele_every = max(1, round(rate_hz / telemetry_hz))
        self.proto = protocol.load()
        self.encoder = HilFrameEncoder()
        self.tele = TelemetryReader()
        self.progress = progress
        self.body = _dynamics.RigidBody()
        self.body.free_dof = [ch in scenario.free_dof for ch in DOF_LETTERS]
        self.log_path = Path(log_path)
        self.override = None            # a setpoint from a live viewer replaces the schedule
        self.live_io = LiveIO(live) if live is not None else None


    def _state(self) -> np.ndarray:
        return state.from_dynamics(self.body.state)

    def _check_target(self) -> dict:
        ident = self.c.request("IDENT")
        if ident["multitype"] != 2:
            raise HilError(f"{self.c.t.name}: multitype {ident['multitype']} is not QUADP (2)")
        try:
            return self.c.request("QH_BOARD_INFO")
        except msp.ErrorFrame:
            raise HilError(f"{self.c.t.name}: a MultiWii board, but not running the quadhil "
                           "firmware (QH_BOARD_INFO refused)") from None

    def _tare(self) -> loadcell.TaredSource:
        t = loadcell.tare(self.source, n=self.tare_samples, timeout=5.0)
        if np.max(t.std) > self.tare_max_std:
            raise HilError(f"load cell not at rest (std {np.round(t.std, 3).tolist()} > "
                           f"{self.tare_max_std}): will not arm")
        return loadcell.TaredSource(self.source, t)

    def run(self) -> RealtimeResult:
        info = self._check_target()
        source = self._tare()
        self.log = log = runlog.RunLog(self.log_path, {"kind": "realtime", "target": self.c.t.name,
                                            "scenario": self.sc.name, "board": info,
                                            "step_axis": self.sc.step_axis,
                                            "period_s": self.period})
        n = round(self.sc.duration / self.period)
        starts = np.zeros(n)
        overruns = 0
        k = 0
        try:
            state = self._state()
            for _ in range(round(0.2 / self.period)):      # a fresh state before arming
                self.c.t.write(self.encoder.encode(state))
                time.sleep(self.period)
            self.c.t.write(msp.request_frame("QH_SETPOINT", self.sc.schedule[0][1].msp()))
            self.c.t.write(self.encoder.encode(state))
            if self.c.request("QH_ARM", {"arm": 1})["armed"] != 1:
                raise HilError("the board refused to arm")
            for _ in range(round(SPOOL_S / self.period)):     # rotors spin up, body held
                self.c.t.write(self.encoder.encode(state))
                time.sleep(self.period)
            sp_prev = None
            t0 = time.perf_counter()
            for k in range(n):
                due = t0 + k * self.period
                while (now := time.perf_counter()) < due:
                    time.sleep(min(due - now, 0.001))
                starts[k] = now - due
                t = k * self.period
                wrench, stamp = source.read()
                if time.monotonic() - stamp > STALE_S and not isinstance(
                        self.source, loadcell.ReplaySource):
                    raise HilError(f"load-cell stream lost (last reading "
                                   f"{1e3 * (time.monotonic() - stamp):.0f} ms old)")
                self.body.step(wrench, self.period)
                state = self._state()
                sp = self.override or self.sc.setpoint_at(t)
                data = self.encoder.encode(state)
                if self.live_io:
                    data += self.live_io.outgoing(self, t)
                if sp != sp_prev:
                    data += msp.request_frame("QH_SETPOINT", sp.msp())
                    sp_prev = sp
                if k % self.tele_every == 0:
                    data += msp.request_frame("QH_TELEMETRY")
                self.c.t.write(data)
                self.tele.feed(self.c.t.read_nowait())
                row = [t + self.period, *state, *sp.row(), *wrench, *([None] * 4),
                       *telemetry_row(self.tele.take())]
                log.row(row)
                if self.live_io:
                    self.live_io.incoming(self, row, state)
                if time.perf_counter() - due > self.period:
                    overruns += 1
                if self.progress and k % 125 == 0:
                    self.progress(k, n)
        finally:
            self._disarm()
            steps = k + 1
            jitter = starts[:steps] * 1e6
            stats = {"mean": float(jitter.mean()), "p99": float(np.percentile(jitter, 99)),
                     "max": float(jitter.max())}
            log.close(overruns=overruns, jitter_us=stats)
            if self.live_io:
                self.live_io.close()
        if self.progress:
            self.progress(n, n)
        return RealtimeResult(log.path, n, overruns, stats, self.tele.latest or {})

    def _disarm(self) -> None:
        """Best effort, several times: the link may be what failed."""
        for _ in range(3):
            try:
                self.c.t.write(msp.request_frame("QH_ARM", {"arm": 0}))
            except Exception:
                pass
            time.sleep(0.01)
