"""Run logs: a CSV with a header (SI units in the column names) plus a JSON sidecar describing
the run. Rows are flushed at least once per wall second so a killed run keeps its data."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

from quadhil import axes, state

STATE_COLUMNS = state.COLUMNS
SETPOINT_COLUMNS = ["sp_mode", "sp_x_m", "sp_y_m", "sp_z_m", "sp_roll_rad", "sp_pitch_rad",
                    "sp_yaw_rad"]
WRENCH_COLUMNS = ["fx_N", "fy_N", "fz_N", "mx_Nm", "my_Nm", "mz_Nm"]
MOTOR_COLUMNS = ["m1_us", "m2_us", "m3_us", "m4_us"]
# Firmware telemetry (QH_TELEMETRY), polled at a lower rate; empty between samples.
FIRMWARE_COLUMNS = ["fw_flags", "fw_roll_sp_rad", "fw_pitch_sp_rad", "fw_yaw_sp_rad",
                    "fw_z_sp_m", "fw_uy_us", "fw_up_us", "fw_ur_us", "fw_uz_us", "fw_cycle_us",
                    "fw_cycle_max_us", "fw_hil_frames", "fw_rx_bad"]
COLUMNS = ["t_s"] + STATE_COLUMNS + SETPOINT_COLUMNS + WRENCH_COLUMNS + MOTOR_COLUMNS \
    + FIRMWARE_COLUMNS

# Which state column and setpoint column belong to each step axis.
AXIS_COLUMNS = {n: (a.column, a.setpoint_column) for n, a in axes.AXES.items()}


class RunLog:
    """Append rows (sequences in COLUMNS order); the sidecar is written at open and on close."""

    def __init__(self, path: str | Path, meta: dict) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.meta = dict(meta)
        self.f = open(self.path, "w", newline="")
        self.w = csv.writer(self.f)
        self.w.writerow(COLUMNS)
        self.last_flush = time.monotonic()
        self.rows = 0
        self.write_sidecar()

    @property
    def sidecar(self) -> Path:
        return self.path.with_suffix(".json")

    def write_sidecar(self) -> None:
        tmp = self.sidecar.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.meta, indent=2, sort_keys=True, default=str) + "\n")
        tmp.replace(self.sidecar)

    def row(self, values) -> None:
        """values[0] is the time: 10 significant digits keep 8 ms steps distinct for 10^6 s
        (6 would merge them after 1000 s); the rest are written to 6."""
        t, *rest = values
        self.w.writerow([f"{t:.10g}", *("" if v is None else (f"{v:.6g}" if isinstance(v, float)
                                                                 else v) for v in rest)])
        self.rows += 1
        now = time.monotonic()
        if now - self.last_flush >= 1.0:
            self.f.flush()
            self.last_flush = now

    def close(self, **extra) -> None:
        if self.f.closed:
            return
        self.f.close()
        self.meta.update(extra, rows=self.rows)
        self.write_sidecar()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
