"""The real-HIL vehicle: a (tared) load cell on the test stand feeding the 6-DOF rigid body, so
the host flies the vehicle in simulation from the wrench the real rotors make (the paper's loop).
"""

from __future__ import annotations

import time

import numpy as np

from quadhil import _dynamics, state
from quadhil.vehicle import loadcell
from quadhil.vehicle.plant import DOF_LETTERS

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
