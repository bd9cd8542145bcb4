"""The test stands. LoadCellRig, the real-HIL vehicle: a (tared) load cell on the test stand
feeding the 6-DOF rigid body, so the host flies the vehicle in simulation from the wrench the real
rotors make (the paper's loop). ClampedRigStream: the stand an emulated board's rotors push on,
streaming its load cell as a real one does.
"""

from __future__ import annotations

import socket
import time

import numpy as np

from quadhil import _dynamics, state
from quadhil.vehicle import loadcell
from quadhil.scenario import DOF_LETTERS

STALE_S = 0.05          # a load-cell reading older than this means the stream is lost


class LoadCellLost(RuntimeError):
    """The load-cell stream stopped: the run must end and the board disarm."""


class LoadCellRig:
    """Before each exchange with the board: read the load cell, integrate the rigid body one
    period. Replayed recordings carry their own timestamps, so they are never stale."""

    def __init__(self, source: loadcell.LoadCellSource, free_dof: str,
                 check_stale: bool = True) -> None:
        self.source = source
        self.body = _dynamics.RigidBody()
        self.body.free_dof = [ch in free_dof for ch in DOF_LETTERS]
        self.check_stale = check_stale
        self.wrench = np.zeros(6)
        self.state = state.from_dynamics(self.body.state)

    def before_exchange(self, t: float, dt: float) -> None:
        wrench, stamp = self.source.read()
        age = time.monotonic() - stamp
        if self.check_stale and age > STALE_S:
            raise LoadCellLost(f"load-cell stream lost (last reading {1e3 * age:.0f} ms old)")
        self.body.step(wrench, dt)
        self.wrench = wrench
        self.state = state.from_dynamics(self.body.state)

    def after_exchange(self, motors_us, dt: float) -> None:
        pass


class ClampedRigStream:
    """The test stand for a free-running emulated board: the plant's rotors driven by the
    emulator's motor outputs, the vehicle clamped (every DOF locked), its load-cell wrench sent
    as lines of six values over UDP, like a DAQ streaming a real cell. on_slice() is called
    between the emulator's real-time slices."""

    def __init__(self, address: tuple[str, int], params=None):
        self.plant = _dynamics.Plant(params or _dynamics.PlantParams())
        self.plant.body.free_dof = [False] * 6
        self.address = address
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._t = None
        self.sent = 0

    def on_slice(self, emu) -> None:
        t = emu.time_s
        if self._t is not None and t > self._t:
            self.plant.step(emu.motors_us(), t - self._t)
            w = self.plant.wrench_measured
            self._sock.sendto((",".join(f"{v:.6g}" for v in w) + "\n").encode(), self.address)
            self.sent += 1
        self._t = t

    def close(self) -> None:
        self._sock.close()
