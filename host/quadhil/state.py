"""The vehicle state, in one schema: the order of the state vector the host passes around, each
component's name, SI unit and wire scaling, and where it comes from in the dynamics core's state.

The run log's state columns, the HIL frame encoder's field mapping and the conversion from the
dynamics core all derive from STATE, so the three cannot drift apart."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Component:
    name: str
    unit: str           # SI unit as written in the log column name
    scale: str          # protocol.toml [scale] key of its wire encoding


STATE: tuple[Component, ...] = (
    Component("x", "m", "pos"), Component("y", "m", "pos"), Component("z", "m", "pos"),
    Component("vx", "mps", "vel"), Component("vy", "mps", "vel"), Component("vz", "mps", "vel"),
    Component("roll", "rad", "angle"), Component("pitch", "rad", "angle"),
    Component("yaw", "rad", "angle"),
    Component("p", "radps", "rate"), Component("q", "radps", "rate"),
    Component("r", "radps", "rate"),
)
NAMES = tuple(c.name for c in STATE)
COLUMNS = [f"{c.name}_{c.unit}" for c in STATE]


def from_dynamics(s: dict) -> np.ndarray:
    """A dynamics-core state dict (pos, vel in N; ypr as yaw, pitch, roll; body rates) -> the
    state vector in STATE order."""
    return np.concatenate((s["pos"], s["vel"], s["ypr"][::-1], s["rates"]))
