"""What a run flies: a setpoint schedule in attitude or position mode (docs/design.md,
"Setpoint modes"), its duration, the free degrees of freedom, and the seeded disturbances."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace
from pathlib import Path


from quadhil import axes, protocol
from quadhil.errors import InputError

MODES = protocol.load().enum("mode")
# A step run flies this long past its window, so that the paper's window after motion onset
# (which follows the command by up to a few hundred ms) is complete in every command's run.
TAIL_S = 1.0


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
            raise InputError(f"setpoint mode must be one of {', '.join(MODES)}, not {self.mode!r}")

    def msp(self) -> dict:
        return {"mode": MODES[self.mode], **{name: _raw(getattr(self, name), name)
                                             for name in ("x", "y", "z", "yaw", "roll", "pitch")}}

    def row(self) -> list:
        return [MODES[self.mode], self.x, self.y, self.z, self.roll, self.pitch, self.yaw]


def _lsb(name: str) -> float:
    return protocol.load().scale["angle" if name in axes.ANGLE_AXES else "pos"]


def wire_limit(name: str) -> float:
    """The largest setpoint of an axis (rad or m) the QH_SETPOINT frame carries."""
    return 32767 * _lsb(name)


def _raw(value: float, name: str) -> int:
    q = value / _lsb(name)
    if not (math.isfinite(q) and -32768 <= round(q) <= 32767):
        raise InputError(f"setpoint {name} = {value} is outside the wire range "
                         f"+-{wire_limit(name):.4g}")
    return round(q)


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


DOF_LETTERS = "xyzrpy"      # x, y, z, roll, pitch, yaw: the order of _dynamics free_dof


@dataclass(frozen=True)
class Probe:
    """A logarithmic chirp added to the state the board is sent (not to the vehicle's): the
    measurement of `axis` (a STATE component: pitch, x, ...) gets n(t) and its rate component
    (q, vx, ...) dn/dt, so the board's loop sees a consistent perturbed measurement. Between
    `start` and start + `duration` (s) the frequency rises from f0 to f1 (Hz); amplitude in the
    axis's SI unit. Breaking the loop there, L = -Y/M with M = Y + N what the board saw."""
    axis: str
    amplitude: float
    f0: float
    f1: float
    start: float
    duration: float

    def __post_init__(self) -> None:
        if self.axis not in RATE_OF:
            raise InputError(f"probe axis must be one of {', '.join(RATE_OF)}, not {self.axis!r}")
        if not (0 < self.f0 < self.f1 and self.duration > 0 and self.amplitude > 0):
            raise InputError("a probe needs 0 < f0 < f1, duration > 0 and amplitude > 0")

    def value(self, t):
        """(n, dn/dt) at t (s, scalar or array); 0 outside the chirp."""
        import numpy as np      # the scenario table itself loads without numpy (the CLI parser)

        t = np.asarray(t, dtype=float)
        tau = np.clip(t - self.start, 0.0, self.duration)
        k = math.log(self.f1 / self.f0) / self.duration
        phase = 2 * math.pi * self.f0 * np.expm1(k * tau) / k
        on = (t >= self.start) & (t - self.start <= self.duration)
        n = np.where(on, self.amplitude * np.sin(phase), 0.0)
        rate = np.where(on, self.amplitude * np.cos(phase) * 2 * math.pi * self.f0 *
                        np.exp(k * tau), 0.0)
        return n, rate


# The rate component a probed measurement carries (state.STATE names)
RATE_OF = {"x": "vx", "y": "vy", "z": "vz", "roll": "p", "pitch": "q", "yaw": "r"}


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float                 # s after arming
    schedule: tuple[tuple[float, Setpoint], ...]   # (time, setpoint), sorted, first at 0
    free_dof: str = DOF_LETTERS     # the rig's free degrees of freedom, a subset
    disturbances: Disturbances = field(default_factory=Disturbances)
    seed: int = 0
    step_axis: str | None = None    # the axis a step scenario moves, for metrics and plots
    step_size: float = 0.0
    probe: Probe | None = None      # a chirp on the measurement the board is sent

    def setpoint_at(self, t: float) -> Setpoint:
        """The last entry with t0 <= t (the first entry before any): bisected, so a schedule of
        a setpoint per step (a chirp) costs log n per step."""
        i = bisect.bisect_right(self.schedule, t, key=lambda entry: entry[0])
        return self.schedule[max(i - 1, 0)][1]

    @property
    def step_time(self) -> float | None:
        """When a step scenario commands its step (s, the log's time base); None otherwise."""
        return self.schedule[1][0] if self.step_axis and len(self.schedule) > 1 else None

    def with_(self, **kw) -> "Scenario":
        return replace(self, **kw)


def step(axis: str, size: float | None = None, window: float | None = None,
         lead: float = 1.0, **kw) -> Scenario:
    """A step of `size` on `axis` (z: a climb of `size` metres, i.e. z decreases) after `lead`
    seconds of hover at the origin, flown for `window` (default the axis's) and TAIL_S seconds
    after the step: the one definition of a step run's length that every command flies."""
    if axis not in axes.AXES:
        raise InputError(f"step axis must be one of {', '.join(axes.NAMES)}, not {axis!r}")
    a = axes.AXES[axis]
    size = a.step_size if size is None else size
    window = a.window_s if window is None else window
    hold = Setpoint(mode=a.mode)
    target = {"z": replace(hold, z=-size)}.get(axis) or replace(hold, **{axis: size})
    return Scenario(name=f"step-{axis}", duration=lead + window + TAIL_S,
                    schedule=((0.0, hold), (lead, target)), free_dof=kw.pop("free_dof", a.rig),
                    step_axis=axis, step_size=size, **kw)


def hover(duration: float = 10.0, **kw) -> Scenario:
    return Scenario(name="hover", duration=duration,
                    schedule=((0.0, Setpoint(mode="position")),), **kw)


def is_header(row: list[str]) -> bool:
    """A CSV's first row names its columns (t_s, ...); a row of numbers with a typo is data to
    be refused, not a header to skip."""
    return bool(row) and row[0].strip()[:1].isalpha()


def from_csv(path: str, **kw) -> Scenario:
    """A waypoint list: CSV rows t_s, mode (attitude|position), x_m, y_m, z_m, roll_deg,
    pitch_deg, yaw_deg (a header line allowed); each row's setpoint holds until the next row's
    time; the run lasts until the last row's time plus 5 s. Bad rows name the line."""
    import csv
    rows = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:    # a BOM is no header
            for n, row in enumerate(csv.reader(f), 1):
                waypoint = _waypoint(path, n, row)
                if waypoint is None:
                    continue
                if rows and waypoint[0] <= rows[-1][0]:
                    raise InputError(f"{path}: line {n}: time {waypoint[0]} does not increase")
                rows.append(waypoint)
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text CSV file (not UTF-8)") from None
    except csv.Error as e:
        raise InputError(f"{path}: not a CSV file ({e})") from None
    if not rows:
        raise InputError(f"{path}: no waypoints")
    if rows[0][0] != 0.0:
        rows.insert(0, (0.0, Setpoint(mode=rows[0][1].mode)))
    return Scenario(name=Path(path).stem, duration=rows[-1][0] + 5.0, schedule=tuple(rows), **kw)


def _waypoint(path: str, n: int, row: list[str]) -> tuple[float, Setpoint] | None:
    """Line n of a waypoint list as (t, setpoint); None for a comment or the header."""
    if not row or row[0].strip().startswith("#"):
        return None
    try:
        t = float(row[0])
    except ValueError:
        if n == 1 and is_header(row):
            return None
        raise InputError(f"{path}: line {n}: time {row[0]!r} is not a number") from None
    if not (math.isfinite(t) and t >= 0):
        raise InputError(f"{path}: line {n}: time {row[0]!r} must be a finite number >= 0")
    try:
        if len(row) < 8:
            raise IndexError
        x, y, z, roll, pitch, yaw = (float(v) for v in row[2:8])
        sp = Setpoint(mode=row[1].strip(), x=x, y=y, z=z, roll=math.radians(roll),
                      pitch=math.radians(pitch), yaw=math.radians(yaw))
        sp.msp()
    except (ValueError, IndexError) as e:
        why = str(e) if isinstance(e, ValueError) else f"too few columns ({len(row)} of 8)"
        raise InputError(f"{path}: line {n}: {why} (rows are t_s,mode,x_m,y_m,z_m,"
                         "roll_deg,pitch_deg,yaw_deg)") from None
    return t, sp
