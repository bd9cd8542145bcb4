"""The board's preprogrammed trajectory over MSP (QH_TRAJ_SET_POINT / QH_TRAJ_POINT / QH_TRAJ_CMD,
protocol.toml): waypoints in SI units, validated and scaled here, uploaded to / read back from
the board's table, and the commands that start, stop, clear and save it. `setpoint` models what
the firmware plays (firmware/lib/fc/trajectory.h), for plots and checks.

The table plays only while the board's setpoint_source (QH_CONFIG) is `trajectory`; before its
first point's time and after a stop the board holds its QH_SETPOINT, which the table leaves at the
point it stopped at (the last point once finished). The table supplies x, y, z and yaw; the mode,
roll and pitch are the QH_SETPOINT's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from quadhil.board import msp
from quadhil import protocol

_P = protocol.load()
MAX_POINTS = _P.raw["controller"]["trajectory_points"]
INTERP = _P.enum("interp")
CMD = _P.enum("traj_cmd")
STATE = {v: k for k, v in _P.enum("traj_state").items()}
_S = _P.scale
_I16 = 32767                     # INT16_MIN is refused by the board
_U16 = 65535
_PI = int(math.pi / _S["angle"] + 0.5)  # the board's yaw limit, in angle LSB (fastmath.h)


class TrajectoryError(ValueError):
    """A table the board would refuse, or a command it refused; the message says why."""


@dataclass(frozen=True)
class Waypoint:
    """One point: t seconds after the start; x, y, z in m (N-E-D, z down: altitude = -z); yaw in
    rad; interp "step" (hold until the next point's time) or "linear" (ramp to the next)."""
    t: float
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0
    interp: str = "step"


def _scaled(name: str, value: float, unit: str, lo: int, hi: int) -> int:
    raw = round(value / _S[unit]) if math.isfinite(value) else None
    if raw is None or not lo <= raw <= hi:
        raise TrajectoryError(f"{name} = {value} is out of range "
                              f"[{lo * _S[unit]:g}, {hi * _S[unit]:g}]")
    return raw


def to_raw(index: int, p: Waypoint) -> dict:
    """QH_TRAJ_SET_POINT fields of point `index`."""
    if p.interp not in INTERP:
        raise TrajectoryError(f"point {index}: interp must be one of {sorted(INTERP)}, "
                              f"got {p.interp!r}")
    where = f"point {index}"
    return dict(index=index, t=_scaled(f"{where} t", p.t, "time", 0, _U16),
                x=_scaled(f"{where} x", p.x, "pos", -_I16, _I16),
                y=_scaled(f"{where} y", p.y, "pos", -_I16, _I16),
                z=_scaled(f"{where} z", p.z, "pos", -_I16, _I16),
                yaw=_scaled(f"{where} yaw", p.yaw, "angle", -_PI, _PI),
                interp=INTERP[p.interp])


def from_raw(d: dict) -> Waypoint:
    """A QH_TRAJ_POINT reply (or QH_TRAJ_SET_POINT fields) in SI units."""
    names = {v: k for k, v in INTERP.items()}
    return Waypoint(t=d["t"] * _S["time"], x=d["x"] * _S["pos"], y=d["y"] * _S["pos"],
                    z=d["z"] * _S["pos"], yaw=d["yaw"] * _S["angle"],
                    interp=names.get(d["interp"], str(d["interp"])))


def validate(points: Sequence[Waypoint]) -> list[dict]:
    """The raw points of a table the board will start: 1..MAX_POINTS points, times strictly
    increasing on the wire's 10 ms grid, every value inside its field."""
    points = list(points)
    if not points:
        raise TrajectoryError("a trajectory needs at least one point")
    if len(points) > MAX_POINTS:
        raise TrajectoryError(f"{len(points)} points: the board holds at most {MAX_POINTS}")
    raw = [to_raw(i, p) for i, p in enumerate(points)]
    for i in range(1, len(raw)):
        if raw[i]["t"] <= raw[i - 1]["t"]:
            raise TrajectoryError(
                f"point {i}: t = {points[i].t} s must come after point {i - 1}'s "
                f"{points[i - 1].t} s (by at least {_S['time'] * 1000:g} ms)")
    return raw


def _command(client: msp.MspClient, cmd: str) -> dict:
    try:
        reply = client.request("QH_TRAJ_CMD", {"cmd": CMD[cmd]})
    except msp.ErrorFrame as e:
        why = {"start": "the board's setpoint_source must be 'trajectory' and its table "
                        "non-empty with increasing times",
               "save": "the board saves only while disarmed"}.get(cmd, "refused")
        raise TrajectoryError(f"{cmd}: {why} ({e})") from None
    return dict(reply, state=STATE.get(reply["state"], reply["state"]))


def status(client: msp.MspClient) -> dict:
    """{"state": "idle" | "running" | "finished", "count", "segment", "elapsed" (s)}."""
    s = _command(client, "status")
    return dict(s, elapsed=s["elapsed"] * _S["time"])


def start(client: msp.MspClient) -> dict:
    return _command(client, "start")


def stop(client: msp.MspClient) -> dict:
    return _command(client, "stop")


def clear(client: msp.MspClient) -> dict:
    return _command(client, "clear")


def save(client: msp.MspClient) -> dict:
    """Writes the board's whole config image (gains and system settings too) to its EEPROM."""
    return _command(client, "save")


def upload(client: msp.MspClient, points: Iterable[Waypoint], verify: bool = True) -> int:
    """Replaces the board's table (clear, then every point in order); with verify, reads it
    back. Returns the point count. The board refuses while a table is playing."""
    raw = validate(list(points))
    if status(client)["state"] == "running":
        raise TrajectoryError("the board's trajectory is running: stop it first")
    clear(client)
    for r in raw:
        try:
            client.request("QH_TRAJ_SET_POINT", r)
        except msp.ErrorFrame as e:
            raise TrajectoryError(f"point {r['index']}: refused by the board ({e})") from None
    if verify:
        back = [dict(client.request("QH_TRAJ_POINT", {"index": i})) for i in range(len(raw))]
        for want, got in zip(raw, back):
            if got.pop("count") != len(raw) or got != want:
                raise TrajectoryError(f"point {want['index']}: read back {got}, wrote {want}")
    return len(raw)


def download(client: msp.MspClient) -> list[Waypoint]:
    """The board's table."""
    n = status(client)["count"]
    return [from_raw(client.request("QH_TRAJ_POINT", {"index": i})) for i in range(n)]


def setpoint(points: Sequence[Waypoint], t: float,
             hold: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
             ) -> tuple[float, float, float, float]:
    """x, y, z, yaw the board's table gives t s after its start; `hold` (the QH_SETPOINT's x, y,
    z, yaw) before the first point's time. Yaw ramps take the short way round."""
    if not points or t < points[0].t:
        return hold
    for p, q in zip(points, points[1:]):
        if p.t <= t < q.t:
            if p.interp == "step":
                return p.x, p.y, p.z, p.yaw
            f = (t - p.t) / (q.t - p.t)
            dyaw = math.remainder(q.yaw - p.yaw, 2 * math.pi)
            yaw = math.remainder(p.yaw + dyaw * f, 2 * math.pi)
            return (p.x + (q.x - p.x) * f, p.y + (q.y - p.y) * f, p.z + (q.z - p.z) * f, yaw)
    last = points[-1]
    return last.x, last.y, last.z, last.yaw
