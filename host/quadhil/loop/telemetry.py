"""The board's QH_TELEMETRY reply as run-log values (runlog.FIRMWARE_COLUMNS, SI units)."""

from __future__ import annotations

from quadhil import protocol
from quadhil.loop import runlog

# Per firmware column: the QH_TELEMETRY fields summed into it and the [scale] key its LSB is
# in (None: the integer as sent). The native loop (loop/native.py) writes the same table.
COLUMNS: tuple[tuple[tuple[str, ...], str | None], ...] = (
    (("flags",), None), (("roll_sp",), "angle"), (("pitch_sp",), "angle"),
    (("yaw_sp",), "angle"), (("z_sp",), "pos"), (("uy",), None), (("up",), None),
    (("ur",), None), (("uz",), None), (("cycle_us",), None), (("cycle_max_us",), None),
    (("hil_frames",), None), (("rx_bad_crc", "rx_bad_size", "rx_bad_value", "rx_timeout"), None),
)
assert len(COLUMNS) == len(runlog.FIRMWARE_COLUMNS)

_EMPTY = [None] * len(runlog.FIRMWARE_COLUMNS)


def telemetry_row(t: dict | None) -> list:
    """Values for the firmware columns; empty cells between polls (t None)."""
    if t is None:
        return _EMPTY
    s = protocol.load().scale
    return [(sum(t[f] for f in fields) * s[scale]) if scale else sum(t[f] for f in fields)
            for fields, scale in COLUMNS]
