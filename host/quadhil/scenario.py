"""What a run flies: a setpoint schedule in attitude or position mode (DESIGN.md, "Setpoint
modes"), its duration, the free degrees of freedom, and the seeded disturbances."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from . import protocol

MODES = protocol.load().enum("mode")


@dataclass(frozen=True)
class Setpoint:
    mode: str = "attitude"          # "attitude": roll/pitch/yaw/z; "position": x/y/z/yaw
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0                  # m, down
    roll: float = 0.0               # rad
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"setpoint mode must be one of {', '.join(MODES)}, not {self.mode!r}")

    def msp(self) -> dict:
        s = protocol.load().scale
        return {"mode": MODES[self.mode], "x": _raw(self.x, s["pos"], "x"),
                "y": _raw(self.y, s["pos"], "y"), "z": _raw(self.z, s["pos"], "z"),
                "yaw": _raw(self.yaw, s["angle"], "yaw"), "roll": _raw(self.roll, s["angle"], "roll"),
                "pitch": _raw(self.pitch, s["angle"], "pitch")}

    def row(self) -> list:
        return [MODES[self.mode], self.x, self.y, self.z, self.roll, self.pitch, self.yaw]


def _raw(value: float, lsb: float, name: str) -> int:
    raw = round(value / lsb)
    if not -32768 <= raw <= 32767:
        raise ValueError(f"setpoint {name} = {value} is outside the wire range "
                         f"+-{32767 * lsb:.4g}")
    return raw


@dataclass(frozen=True)
class Disturbances:
    """All seeded by the run's seed. Forces in N (N frame), times in s."""
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std: float = 0.0           # N, first-order filtered white noise per axis
    gust_tau: float = 1.0           # s
    loadcell_noise: float = 0.0     # N and N m (std of white noise per channel)
    loadcell_bias: tuple[float, ...] = (0.0,) * 6
    latency: float = 0.0            # s, telemetry delay (rounded to whole steps)
    jitter: float = 0.0             # s, uniform +- injection-time jitter within a step
    drop: float = 0.0               # probability that a HIL state frame is lost
    hil_cut: float | None = None    # s after arming: the HIL stream stops for good (link loss)


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float                 # s after arming
    schedule: tuple[tuple[float, Setpoint], ...]   # (time, setpoint), sorted, first at 0
    free_dof: str = "xyzrpy"        # subset of "xyzrpy" (x, y, z, roll, pitch, yaw)
    disturbances: Disturbances = field(default_factory=Disturbances)
    seed: int = 0
    step_axis: str | None = None    # the axis a step scenario moves, for metrics and plots
    step_size: float = 0.0

    def setpoint_at(self, t: float) -> Setpoint:
        current = self.schedule[0][1]
        for t0, sp in self.schedule:
            if t0 <= t:
                current = sp
        return current

    def with_(self, **kw) -> "Scenario":
        return replace(self, **kw)


# The paper's step protocol (DESIGN.md): size, window, setpoint mode, and the rig each used.
STEP_DEFAULTS = {
    "roll": (math.radians(15.0), 5.0, "attitude", "xyzrpy"),
    "pitch": (math.radians(15.0), 5.0, "attitude", "xyzrpy"),
    "yaw": (math.radians(30.0), 5.0, "attitude", "xyzrpy"),
    "z": (1.25, 14.0, "position", "zrpy"),
    "x": (0.75, 10.0, "position", "xyzrpy"),
    "y": (0.75, 10.0, "position", "xyzrpy"),
}


def step(axis: str, size: float | None = None, window: float | None = None,
         lead: float = 1.0, **kw) -> Scenario:
    """A step of `size` on `axis` (z: a climb of `size` metres, i.e. z decreases) after `lead`
    seconds of hover at the origin, flown for `window` seconds after the step."""
    if axis not in STEP_DEFAULTS:
        raise ValueError(f"step axis must be one of {', '.join(STEP_DEFAULTS)}, not {axis!r}")
    d_size, d_window, mode, dof = STEP_DEFAULTS[axis]
    size = d_size if size is None else size
    window = d_window if window is None else window
    hold = Setpoint(mode=mode)
    target = {"z": replace(hold, z=-size)}.get(axis) or replace(hold, **{axis: size})
    return Scenario(name=f"step-{axis}", duration=lead + window,
                    schedule=((0.0, hold), (lead, target)), free_dof=kw.pop("free_dof", dof),
                    step_axis=axis, step_size=size, **kw)


def hover(duration: float = 10.0, **kw) -> Scenario:
    return Scenario(name="hover", duration=duration,
                    schedule=((0.0, Setpoint(mode="position")),), **kw)
