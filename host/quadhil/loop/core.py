"""The closed loop: the one per-step sequence that lockstep and real-time runs share.

One step: take the setpoint (the scenario's, or a live viewer's), the viewer's commands, the
HIL state frame (through the scenario's link impairments: latency, drops, a cut) and the
telemetry poll, as one burst of MSP bytes; exchange it with the board; let the vehicle take the
step; log the row; hand the sample to the viewer. What differs between runs is plugged in: the
board link (the emulator stepped in lockstep, or a serial port), the vehicle (the simulated
plant driven by the emulated motor outputs, or a real load cell feeding a rigid body) and the
clock (lockstep, or the wall clock at the HIL rate)."""

from __future__ import annotations

import collections
import time
from typing import Callable, Protocol

import numpy as np

from quadhil import state
from quadhil.board.msp import request_frame
from quadhil.board.replies import ReplyMatcher
from quadhil.loop.hil_frame import HilFrameEncoder, StateOutOfRange
from quadhil.loop.runlog import RunLog
from quadhil.loop.telemetry import telemetry_row
from quadhil.scenario import RATE_OF, Scenario

NO_MOTORS = (None,) * 4         # a real board's pulses are not known to the host
TELEMETRY_REQUEST = request_frame("QH_TELEMETRY")


class RunError(RuntimeError):
    """The run could not go on: the board refused or did not answer, or the vehicle's stream
    failed. The log written so far is kept."""


class BoardLink(Protocol):
    name: str
    matcher: ReplyMatcher

    def exchange(self, data: bytes, t: float = 0.0) -> np.ndarray | None: ...


class Vehicle(Protocol):
    state: np.ndarray       # state.STATE order
    wrench: np.ndarray      # the load cell's (F_C, M_C), N and N m in body axes

    def before_exchange(self, t: float, dt: float) -> None: ...

    def after_exchange(self, motors_us: np.ndarray | None, dt: float) -> None: ...


class Clock(Protocol):
    def start(self) -> None: ...

    def idle(self) -> None: ...

    def begin(self, k: int) -> float: ...

    def end(self, k: int) -> None: ...


_INDEX = {name: i for i, name in enumerate(state.NAMES)}


def probed(sent: np.ndarray, probe, t: float) -> np.ndarray:
    """The state the board is sent: with a scenario.Probe, its chirp added to the probed
    measurement and its rate (the vehicle's own state is untouched)."""
    if probe is None:
        return sent
    n, rate = probe.value(t)
    out = sent.copy()
    out[_INDEX[probe.axis]] += float(n)
    out[_INDEX[RATE_OF[probe.axis]]] += float(rate)
    return out


class ClosedLoop:
    def __init__(self, *, link: BoardLink, vehicle: Vehicle, clock: Clock, scenario: Scenario,
                 log: RunLog, encoder: HilFrameEncoder, dt: float, telemetry_every: int,
                 rng: np.random.Generator, viewer=None,
                 progress: Callable[[int, int], None] | None = None,
                 on_step: Callable[[], None] | None = None, native=None) -> None:
        """native: a loop.native.NativeSteps that runs the steps instead (lockstep runs that
        need no per-step Python hook), or None."""
        self.link, self.vehicle, self.clock = link, vehicle, clock
        self.sc, self.log, self.encoder = scenario, log, encoder
        self.dt = dt
        self.telemetry_every = telemetry_every
        self.rng = rng                  # the link impairments' draws (shared with jitter)
        self.viewer = viewer
        self.progress = progress
        self.on_step = on_step
        self.native = native
        self.board_s = self.vehicle_s = 0.0     # wall time in the exchange and in the vehicle
        self.steps = 0

    def _encode(self, sent: np.ndarray, t: float) -> bytes:
        try:
            return self.encoder.encode(sent)
        except StateOutOfRange as e:
            raise StateOutOfRange(f"{e} at t = {t:.3f} s; the run stopped there and its log up "
                                  f"to then was kept in {self.log.path}") from None

    def run(self, n: int) -> np.ndarray:
        """Fly n steps; returns the last state."""
        if self.native is not None and not self.link.matcher.waiting:
            return self.native.run(self, n)
        dist = self.sc.disturbances
        delay = round(dist.latency / self.dt)
        pending: collections.deque[np.ndarray] = collections.deque()
        per_second = max(1, round(1.0 / self.dt))
        sp_prev = None
        viewer = self.viewer
        vehicle, link = self.vehicle, self.link
        self.clock.start()
        for k in range(n):
            t = self.clock.begin(k)
            vehicle.before_exchange(t, self.dt)
            state = vehicle.state
            sp = (viewer and viewer.override) or self.sc.setpoint_at(t)
            data = viewer.outgoing() if viewer else b""
            if sp != sp_prev:
                data += request_frame("QH_SETPOINT", sp.msp())
                sp_prev = sp
            pending.append(state)
            sent = None
            if dist.hil_cut is not None and t >= dist.hil_cut:
                pending.clear()
            elif len(pending) > delay:
                sent = pending.popleft()
                if dist.drop and self.rng.random() < dist.drop:
                    sent = None
                else:
                    data += self._encode(probed(sent, self.sc.probe, t), t)
            if k % self.telemetry_every == 0:
                data += TELEMETRY_REQUEST
            a = time.perf_counter()
            motors = link.exchange(data, t)
            b = time.perf_counter()
            vehicle.after_exchange(motors, self.dt)
            c = time.perf_counter()
            self.board_s += b - a
            self.vehicle_s += c - b
            state = vehicle.state
            row = [t + self.dt, *state, *sp.row(), *vehicle.wrench,
                   *(NO_MOTORS if motors is None else motors),
                   *telemetry_row(link.matcher.take_telemetry())]
            self.log.row(row)
            self.steps = k + 1
            if viewer:
                viewer.incoming(row, sent)
            if self.on_step:
                self.on_step()
            self.clock.end(k)
            if self.progress and k % per_second == 0:
                self.progress(k, n)
        if self.progress:
            self.progress(n, n)
        return vehicle.state
