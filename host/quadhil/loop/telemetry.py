"""The board's QH_TELEMETRY reply as run-log values (runlog.FIRMWARE_COLUMNS, SI units)."""

from __future__ import annotations

from quadhil import protocol
from quadhil.loop import runlog

_EMPTY = [None] * len(runlog.FIRMWARE_COLUMNS)


def telemetry_row(t: dict | None) -> list:
    """Values for the firmware columns; empty cells between polls (t None)."""
    if t is None:
        return _EMPTY
    s = protocol.load().scale
    return [t["flags"], t["roll_sp"] * s["angle"], t["pitch_sp"] * s["angle"],
            t["yaw_sp"] * s["angle"], t["z_sp"] * s["pos"], t["uy"], t["up"], t["ur"], t["uz"],
            t["cycle_us"], t["cycle_max_us"], t["hil_frames"],
            t["rx_bad_crc"] + t["rx_bad_size"] + t["rx_bad_value"] + t["rx_timeout"]]
