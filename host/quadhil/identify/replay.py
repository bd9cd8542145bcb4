"""Open-loop replay of a flight log through the dynamics: from the logged state at the start of
each segment, the logged inputs drive the model alone to the segment's end, and the predicted
states are compared with the logged ones.

Segments (multiple shooting) keep the replay honest over a long flight: an open-loop attitude
error grows without bound, so each segment restarts from the log; its length sets how long the
drag and inertia act before the comparison. With motor pulses the model is the emulated vehicle
(rotors, load-cell filter, body) and the rotor speeds run on across segments, since they depend
on the pulses only; with a wrench it is the rigid body the HIL rig integrates."""

from __future__ import annotations

import numpy as np

from quadhil import _dynamics, protocol, state
from quadhil.identify.flightlog import FlightLog
from quadhil.experiments.params import plant_defaults
from quadhil.scenario import DOF_LETTERS
from quadhil.vehicle.params import PARAMS, ROTOR_PARAMS
from quadhil.vehicle.plant import set_body_params
from quadhil.errors import InputError

DRAG = tuple(n for n in PARAMS if n[0] in "kc" and n != "kt")
# A residual of 1 is this much state error: the weights of the first pass (the second pass
# weighs each component by its own residual, see fit.py).
SCALES = np.array([0.01] * 3 + [0.02] * 3 + [0.005] * 3 + [0.02] * 3)
ANGLES = slice(6, 9)

def canonical(name: str) -> str:
    """A parameter name as typed (Ixx, KX) -> its canonical form; ValueError names the known."""
    n = name.strip().lower()
    if n not in PARAMS:
        raise InputError(f"unknown parameter {name!r}; known: {', '.join(PARAMS)}")
    return n


def defaults() -> dict[str, float]:
    """The dynamics core's default of every parameter."""
    p = _dynamics.PlantParams()
    out = plant_defaults()
    out.update({n: float(getattr(p.rotors[0], n)) for n in ROTOR_PARAMS})
    return out


def plant_params(values: dict[str, float]) -> _dynamics.PlantParams:
    """Default plant parameters with `values` applied (rotor ones to all four rotors), the
    load cell noise-free: the model of the replay."""
    p = _dynamics.PlantParams()
    set_body_params(p, {k: v for k, v in values.items() if k not in ROTOR_PARAMS})
    for k in range(4):
        r = p.rotors[k]
        for name in ROTOR_PARAMS:
            if name in values:
                setattr(r, name, values[name])
        r.validate()
        p.rotors[k] = r
    return p


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


class Replay:
    """The model of one log: simulate(values) -> predicted states, residuals(values) -> the
    weighted state errors of every row that is not a segment start."""

    def __init__(self, log: FlightLog, kind: str, segment_s: float,
                 free_dof: str | None = None) -> None:
        self.log, self.kind = log, kind
        self.mask = [c in (free_dof or log.free_dof) for c in DOF_LETTERS]
        self.dt = np.diff(log.t, prepend=log.t[0] - np.median(np.diff(log.t)))
        steps = max(2, round(segment_s / float(np.median(np.diff(log.t)))))
        self.starts = np.arange(0, log.rows - 1, steps)
        self.ends = np.append(self.starts[1:], log.rows - 1)
        self.predicted = np.ones(log.rows, bool)
        self.predicted[self.starts] = False
        self.weights = 1.0 / SCALES
        self.motor_min = protocol.load().board["motor_min_us"]

    @property
    def segments(self) -> int:
        return len(self.starts)

    @property
    def segment_ids(self) -> np.ndarray:
        """The segment of each predicted row."""
        return np.searchsorted(self.starts, np.flatnonzero(self.predicted), side="right") - 1

    def simulate(self, values: dict[str, float]) -> np.ndarray:
        if self.kind == "motors":
            return self._motors(values)
        return self._wrench(values)

    def errors(self, values: dict[str, float]) -> np.ndarray:
        """(rows predicted, 12) predicted minus logged states, angles wrapped."""
        e = (self.simulate(values) - self.log.states)[self.predicted]
        e[:, ANGLES] = wrap(e[:, ANGLES])
        return e

    def residuals(self, values: dict[str, float]) -> np.ndarray:
        return (self.errors(values) * self.weights).ravel()

    @staticmethod
    def _reset(model, x: np.ndarray, **kw) -> None:
        model.reset(pos=x[0:3], vel=x[3:6], ypr=x[8:5:-1], rates=x[9:12], **kw)

    def _motors(self, values: dict[str, float]) -> np.ndarray:
        log = self.log
        pp = plant_params(values)
        plant = _dynamics.Plant(pp)
        plant.body.free_dof = self.mask
        r = pp.rotors[0]
        frac = np.clip((log.motors[0] - r.pwm_min_us) / (r.pwm_max_us - r.pwm_min_us), 0, 1)
        speed = list(r.omega_max * frac)      # settled on the first row's pulses
        out = log.states.copy()
        for i0, i1 in zip(self.starts, self.ends):
            self._reset(plant, log.states[i0], rotor_speed=speed)
            x = log.states[i0]
            for k in range(i0 + 1, i1 + 1):
                u = log.motors[k]
                if u.max() > self.motor_min:    # at the minimum the vehicle rests on the stand
                    plant.step(u, self.dt[k])
                    x = state.from_dynamics(plant.state)
                out[k] = x
            speed = list(plant.rotor_speed)
        return out

    def _wrench(self, values: dict[str, float]) -> np.ndarray:
        log = self.log
        body = _dynamics.RigidBody(plant_params(values).body)
        body.free_dof = self.mask
        out = log.states.copy()
        for i0, i1 in zip(self.starts, self.ends):
            self._reset(body, log.states[i0])
            for k in range(i0 + 1, i1 + 1):
                body.step(log.wrench[k], self.dt[k])
                out[k] = state.from_dynamics(body.state)
        return out
