"""The vehicle state, in one schema: the order of the state vector the host passes around, each
component's name and SI unit, and where it comes from in the dynamics core's state (the wire
scaling of each component is its QH_HIL_STATE field's, in protocol.toml).

The run log's state columns, the HIL frame encoder's field mapping and the conversion from the
dynamics core all derive from STATE, so the three cannot drift apart."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Component:
    name: str
    unit: str           # SI unit as written in the log column name


STATE: tuple[Component, ...] = (
    Component("x", "m"), Component("y", "m"), Component("z", "m"),
    Component("vx", "mps"), Component("vy", "mps"), Component("vz", "mps"),
    Component("roll", "rad"), Component("pitch", "rad"), Component("yaw", "rad"),
    Component("p", "radps"), Component("q", "radps"), Component("r", "radps"),
)
NAMES = tuple(c.name for c in STATE)
COLUMNS = [f"{c.name}_{c.unit}" for c in STATE]


def from_dynamics(s: dict) -> np.ndarray:
    """A dynamics-core state dict (pos, vel in N; ypr as yaw, pitch, roll; body rates) -> the
    state vector in STATE order."""
    return np.concatenate((s["pos"], s["vel"], s["ypr"][::-1], s["rates"]))
