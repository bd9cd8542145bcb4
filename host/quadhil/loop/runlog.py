"""Run logs: a CSV with a header (SI units in the column names) plus a JSON sidecar describing
the run and how it ended. The header reaches the disk before the first row, and rows reach it
whole at least once per wall second, so a killed run keeps a readable log."""

from __future__ import annotations

import csv
import io
import json
import signal
import threading
import time
import weakref
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

from quadhil import __version__, axes, files, state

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
# The firmware's own stopwatch: what the board's cycles cost, not what it flew. A change that
# only makes the firmware faster moves these and nothing else.
TIMING_COLUMNS = ["fw_cycle_us", "fw_cycle_max_us"]

# Which state column and setpoint column belong to each step axis.
AXIS_COLUMNS = {n: (a.column, a.setpoint_column) for n, a in axes.AXES.items()}


@contextmanager
def signals_deferred():
    """SIGINT and SIGTERM that arrive in the block are acted on at its end (Python runs signal
    handlers in the main thread only, so elsewhere there is nothing to defer)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held, old = [], {}
    try:
        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, lambda signum, frame: held.append(signum))
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for s in held:
            signal.raise_signal(s)


def outcome(error: BaseException | None) -> dict:
    """How a run ended, for its sidecar: completed; interrupted (a KeyboardInterrupt, whose
    message names the signal when the CLI raised it); or failed, with the error."""
    if error is None:
        return {"status": "completed"}
    if isinstance(error, KeyboardInterrupt):
        return {"status": "interrupted", "reason": str(error) or "KeyboardInterrupt"}
    return {"status": "failed", "reason": f"{type(error).__name__}: {error}"}


# Logs opened and not yet closed: a signal can land after a log opens and before the code that
# owns it is inside its own try (between a constructor's return and the next call); the CLI's
# interrupt handler closes what is left here, so the sidecar still says how the run ended.
_open_logs: "weakref.WeakSet[RunLog]" = weakref.WeakSet()


def close_open_logs(error: BaseException) -> None:
    """Close every log still open as ended by `error`."""
    for log in list(_open_logs):
        log.close(error)


def cells(values) -> list:
    """Row values after the time as the log writes them: floats to 6 significant digits,
    None empty, anything else as it is."""
    return ["" if v is None else (f"{v:.6g}" if isinstance(v, float) else v) for v in values]


def csv_cells(values) -> str:
    """cells(values) as the CSV text that follows the cell before them: ",a,b,..."."""
    out = io.StringIO()
    csv.writer(out).writerow(cells(values))
    return "," + out.getvalue().removesuffix("\r\n")


class RunLog:
    """Append rows (sequences in COLUMNS order). The sidecar is written at open (status
    "running": a run that never closed its log was killed) and on close (see outcome)."""

    def __init__(self, path: str | Path, meta: dict) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.meta = {"started_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                     "quadhil_version": __version__, **meta, "status": "running"}
        # Rows collect here and go to the file in one write per flush, so the file only ever
        # grows by whole rows (a full file buffer would write a row's first half).
        self.pending = io.StringIO()
        self.w = csv.writer(self.pending)
        self.w.writerow(COLUMNS)
        self.last_flush = time.monotonic()
        self.rows = 0
        self.last_t: float | None = None
        self.f = None
        try:
            with signals_deferred():    # the CSV with its header and the sidecar, or neither
                self.f = open(self.path, "wb")
                self.flush()
                self.write_sidecar()
                _open_logs.add(self)
        except BaseException as e:
            self.close(e)
            raise

    @property
    def sidecar(self) -> Path:
        return self.path.with_suffix(".json")

    def write_sidecar(self) -> None:
        text = json.dumps(self.meta, indent=2, sort_keys=True, default=str) + "\n"
        files.write_atomic(self.sidecar, text.encode())

    def row(self, values) -> None:
        """values[0] is the time: 10 significant digits keep 8 ms steps distinct for 10^6 s
        (6 would merge them after 1000 s); the rest are written to 6."""
        t, *rest = values
        self.w.writerow([f"{t:.10g}", *cells(rest)])
        self.rows += 1
        self.last_t = values[0]
        self._flush_due()

    def rows_text(self, text: str, count: int, last_t: float) -> None:
        """count rows already written as CSV text (the native loop's), the last at last_t."""
        self.pending.write(text)
        self.rows += count
        self.last_t = last_t
        self._flush_due()

    def _flush_due(self) -> None:
        now = time.monotonic()
        if now - self.last_flush >= 1.0:
            self.flush()
            self.last_flush = now

    def flush(self) -> None:
        """The pending rows to the file; a refused write (a full disk) is cut back to the last
        whole row and raised as WriteFailed."""
        at = self.f.tell()
        try:
            self.f.write(self.pending.getvalue().encode())
            self.f.flush()
        except OSError as e:
            self.f.truncate(at)
            raise files.write_failed(self.path, e) from None
        self.pending.seek(0)
        self.pending.truncate()

    def close(self, error: BaseException | None = None, **extra) -> None:
        """The rows written, the sidecar completed with `extra`, the row count, the last row's
        time and how the run ended (`error`: what stopped it, None if it completed)."""
        if self.f is None or self.f.closed:
            return
        _open_logs.discard(self)
        failed = None
        try:
            self.flush()
        except files.WriteFailed as e:
            failed = e
        finally:
            self.f.close()
        self.meta.update(extra, rows=self.rows, last_t_s=self.last_t,
                         **outcome(error or failed))
        try:
            self.write_sidecar()
        except files.WriteFailed as e:
            failed = failed or e
        if failed and error is None:    # the run itself went well: its record did not
            raise failed

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, kind, error, tb) -> None:
        self.close(error)
