"""The step axes, in one table: what each is called, its display unit, its log columns, the
controller loop it exercises, its settling band and the paper's step protocol for it.

Every place that needs an axis property reads it here (the CLI's choices, metrics windows, plots,
settling bands, tuning's loop choice, the live view's step buttons)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadhil.errors import InputError


@dataclass(frozen=True)
class Axis:
    name: str
    label: str              # what a person reads: "altitude" for z (up positive: -z), else name
    unit: str               # display unit: "deg" for angles, "m" for positions
    scale: float            # SI (rad, m) -> display unit
    column: str             # the state column of the run log
    setpoint_column: str    # the setpoint column of the run log
    loop: str               # protocol.toml [[loop]] the step exercises most directly
    settle_band: float      # SI: settled once the error stays within this (acceptance tolerances)
    step_size: float        # SI: the paper's step (z: a climb of this many metres)
    window_s: float         # s judged after the step (the paper's windows)
    mode: str               # setpoint mode the step is flown in
    rig: str                # free degrees of freedom of the paper's rig for this step (xyzrpy)

    @property
    def is_angle(self) -> bool:
        return self.unit == "deg"

    def display(self, si: float) -> float:
        """A size or a magnitude in SI (rad or m: a step, a band, an RMSE) in the display unit
        (deg or m)."""
        return si * self.scale

    def from_display(self, value: float) -> float:
        """A size typed in the display unit (deg or m) -> SI; a z step is a climb either way."""
        return math.radians(value) if self.is_angle else value

    def display_value(self, si):
        """A value of the axis's log column (rad; m, z down) as a person reads it: deg, or m with
        z as altitude (up positive), as summaries and plots show it."""
        return -si if self.name == "z" else si * self.scale

    def from_display_value(self, value: float) -> float:
        """The inverse of display_value: what a person typed -> the log column's SI value."""
        return -value if self.name == "z" else self.from_display(value)

    def si(self, value: float, unit: str | None, option: str, value_of_column: bool) -> float:
        """A typed value with its unit (None: the display unit) -> SI: a size, or, with
        value_of_column, a value of the log column (z as altitude). A unit of the wrong kind for
        the axis is refused naming the option."""
        kinds = ("deg", "rad") if self.is_angle else ("m",)
        if unit is not None and unit not in kinds:
            raise InputError(f"{option} {value:g}{unit}: {self.name} is "
                             f"{'an angle' if self.is_angle else 'a position'}: give "
                             f"{' or '.join(kinds)}")
        if unit == "rad":
            return value
        return (self.from_display_value if value_of_column else self.from_display)(value)


_DEG = 180.0 / math.pi


def _angle(name: str, loop: str, band_deg: float, step_deg: float, rig: str) -> Axis:
    return Axis(name, name, "deg", _DEG, f"{name}_rad", f"sp_{name}_rad", loop, math.radians(band_deg),
                math.radians(step_deg), 5.0, "attitude", rig)


def _position(name: str, loop: str, window: float, rig: str) -> Axis:
    size = 1.25 if name == "z" else 0.75
    return Axis(name, "altitude" if name == "z" else name, "m", 1.0, f"{name}_m", f"sp_{name}_m", loop, 0.05, size, window,
                "position", rig)


AXES: dict[str, Axis] = {a.name: a for a in (
    # The paper's rigs: pitch (and roll, the same stand turned) on the single-axis stand that
    # pivots about the load-cell point C; yaw flown free in the motion-capture facility.
    _angle("roll", "roll", 1.0, 15.0, "r"),
    _angle("pitch", "pitch", 1.0, 15.0, "p"),
    _angle("yaw", "yaw", 2.0, 30.0, "xyzrpy"),
    _position("x", "pos_x", 10.0, "xyzrpy"),
    _position("y", "pos_y", 10.0, "xyzrpy"),
    _position("z", "alt", 14.0, "zrpy"),        # the paper's Z runs held x and y at zero
)}
# What the paper's rigs showed, as bounds the factory gains must fly each default step within:
# the most overshoot, settled into the band within the paper's window (Axis.window_s) and not
# oscillating at the end. Pitch: the top of its HIL pitch trials (Table 3, 2.00-15.02 %); yaw, z
# and x: the measured trial of each (Tables 2, 4, 5: 43.67, 29.96, 36.94 %; their HIL trials
# ranged 51.7-103.6, 18.0-70.6 and 14.4-90.0 %). Roll and y by the vehicle's symmetry.
PAPER_OVERSHOOT_PCT = {"roll": 15.0, "pitch": 15.0, "yaw": 43.67, "x": 36.94, "y": 36.94,
                       "z": 29.96}
PAPER_SOURCE = {"roll": "the paper's HIL pitch trials, Table 3, by symmetry",
                "pitch": "the paper's HIL pitch trials, Table 3",
                "yaw": "the paper's measured yaw trial, Table 2",
                "x": "the paper's measured x trial, Table 5",
                "y": "the paper's measured x trial, Table 5, by symmetry",
                "z": "the paper's measured z trial, Table 4"}
NAMES = tuple(AXES)
ANGLE_AXES = tuple(n for n, a in AXES.items() if a.is_angle)


def get(name: str) -> Axis:
    """The axis called `name`; a ValueError names the valid ones."""
    try:
        return AXES[name]
    except KeyError:
        raise InputError(f"unknown axis {name!r}; expected one of {', '.join(NAMES)}") from None
