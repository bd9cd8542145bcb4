"""Load-cell sources: where the wrench that drives the dynamics comes from.

Every source has ``read() -> (wrench, t)``: the latest wrench as a float64 array
(Fx, Fy, Fz, Mx, My, Mz) [N, N m] and its timestamp [s]. The wrench follows the convention of
the dynamics core (``quadhil._dynamics.RigidBody.step``): the force, and the moment about the
load-cell point C, that the rotors and airframe exert on the vehicle, on body axes (x forward,
y right, z down). With the vehicle clamped and the cell tared, hover thrust reads
(0, 0, -m g, 0, 0, 0).

Raw channels in volts go through a 6x6 calibration matrix, ``wrench = calibration @ volts``.
Fold into it the rotation from the sensor's axes to B, the transfer of the moment from the
sensor's reference point to C (M_C = M_ref + r_ref/C x F, linear in F) and the sign: the
clamped vehicle pushes on the cell with exactly this wrench (once tared), so a cell that
reports the load applied to it keeps its sign, one that reports its reaction on the vehicle
is negated.

Sources: ``NidaqSource`` (NI-DAQmx, optional ``nidaqmx`` package), ``LineStreamSource`` (lines
of six comma-separated values over a serial port or UDP), ``ReplaySource`` (a recorded CSV file)
and ``VirtualLoadCell`` (the emulated plant's sensor model); ``rig.ClampedRigStream`` streams
an emulated board's clamped rig like a line source. ``tare`` averages readings at rest
and ``TaredSource`` subtracts the result.
"""

from __future__ import annotations

import math
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
import numpy.typing as npt

from quadhil.loop.runlog import WRENCH_COLUMNS
from quadhil.errors import InputError

__all__ = [
    "LoadCellSource",
    "Tare",
    "tare",
    "TaredSource",
    "NidaqSource",
    "LineStreamSource",
    "ReplaySource",
    "VirtualLoadCell",
]

_POLL_S = 0.001  # wait between polls [s]
_MAX_LINE = 4096  # bytes without a newline before the stream is declared garbled


class LoadCellSource(Protocol):
    def read(self) -> tuple[np.ndarray, float]:
        """Latest wrench (6,) [N, N m] and its timestamp [s]."""
        ...

    def close(self) -> None: ...


class _Channels:
    """Six raw values -> wrench: passed through (units="wrench") or calibrated (units="volts")."""

    def __init__(self, units: str, calibration: npt.ArrayLike | None):
        if units == "wrench":
            if calibration is not None:
                raise InputError("a calibration matrix applies to units='volts' only")
            self._matrix = None
        elif units == "volts":
            if calibration is None:
                raise InputError("units='volts' needs a 6x6 calibration matrix (volts -> wrench)")
            matrix = np.array(calibration, dtype=float)
            if matrix.shape != (6, 6) or not np.all(np.isfinite(matrix)):
                raise InputError(f"calibration must be a finite 6x6 matrix, got shape {matrix.shape}")
            self._matrix = matrix
        else:
            raise InputError(f"units must be 'wrench' or 'volts', not {units!r}")

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """raw: (6,) or (N, 6)."""
        return raw if self._matrix is None else raw @ self._matrix.T


@dataclass(frozen=True)
class Tare:
    offset: np.ndarray  # (6,) mean reading at rest, subtracted by TaredSource
    std: np.ndarray  # (6,) standard deviation of those readings: the stability of the rest state
    n: int


def tare(source: LoadCellSource, n: int = 500, timeout: float = 10.0) -> Tare:
    """Average n new readings (distinct timestamps) of a source at rest."""
    if n < 2:
        raise InputError("tare needs n >= 2 readings")
    samples = []
    last_t = None
    deadline = time.monotonic() + timeout
    while len(samples) < n:
        wrench, t = source.read()
        if t != last_t:
            samples.append(wrench)
            last_t = t
        elif time.monotonic() > deadline:
            raise TimeoutError(f"tare: {len(samples)} of {n} readings within {timeout} s")
        else:
            time.sleep(_POLL_S)
    data = np.array(samples)
    return Tare(offset=data.mean(axis=0), std=data.std(axis=0, ddof=1), n=n)


class TaredSource:
    """A source with a tare offset subtracted."""

    def __init__(self, source: LoadCellSource, tare: Tare):
        self.source = source
        self.tare = tare

    def read(self) -> tuple[np.ndarray, float]:
        wrench, t = self.source.read()
        return wrench - self.tare.offset, t

    def close(self) -> None:
        self.source.close()


def _parse_line(line: bytes) -> np.ndarray | None:
    """Six comma-separated finite numbers, else None."""
    fields = line.split(b",")
    if len(fields) != 6:
        return None
    try:
        values = np.array([float(f) for f in fields])
    except ValueError:
        return None
    return values if np.all(np.isfinite(values)) else None


class NidaqSource:
    """Six analog voltage channels of an NI-DAQmx device, sampled continuously.

    read() returns the newest sample in the driver's buffer (waiting up to ``timeout`` for the
    first), calibrated to a wrench; the timestamp is the host's monotonic clock at the read.
    """

    def __init__(
        self,
        calibration: npt.ArrayLike,
        channels: str = "Dev1/ai0:5",
        rate_hz: float = 1000.0,
        voltage_range: float = 10.0,
        terminal_config: str = "DEFAULT",
        timeout: float = 1.0,
    ):
        try:
            import nidaqmx
            from nidaqmx.constants import READ_ALL_AVAILABLE, AcquisitionType, TerminalConfiguration
        except ImportError as exc:
            raise ImportError(
                "NidaqSource needs the nidaqmx package and NI's NI-DAQmx driver: "
                "pip install 'quadhil[daq]'"
            ) from exc
        self._convert = _Channels("volts", calibration)
        self._read_all = READ_ALL_AVAILABLE
        self._timeout = timeout
        self._latest: np.ndarray | None = None
        self._t = math.nan
        self._task = nidaqmx.Task()
        try:
            self._task.ai_channels.add_ai_voltage_chan(
                channels,
                terminal_config=getattr(TerminalConfiguration, terminal_config),
                min_val=-voltage_range,
                max_val=voltage_range,
            )
            if len(self._task.ai_channels.channel_names) != 6:
                raise InputError(f"{channels!r} must name 6 analog input channels")
            self._task.timing.cfg_samp_clk_timing(rate_hz, sample_mode=AcquisitionType.CONTINUOUS)
            self._task.start()
        except BaseException:
            self._task.close()
            raise

    def read(self) -> tuple[np.ndarray, float]:
        data = self._task.read(number_of_samples_per_channel=self._read_all)
        if len(data[0]) == 0 and self._latest is None:
            data = self._task.read(number_of_samples_per_channel=1, timeout=self._timeout)
        if len(data[0]) > 0:
            self._latest = self._convert(np.array([channel[-1] for channel in data], dtype=float))
            self._t = time.monotonic()
        return self._latest.copy(), self._t

    def close(self) -> None:
        self._task.close()


class LineStreamSource:
    """Lines of six comma-separated values (volts or wrench) from a serial port or UDP.

    url: ``udp://HOST:PORT`` binds a UDP socket there (port 0 picks a free one, see
    ``address``); a datagram may hold one or more lines. Anything else is a pyserial URL
    (``/dev/ttyUSB0``, ``socket://host:port``, ``loop://``, ...). read() drains what has
    arrived and returns the last valid line, waiting up to ``timeout`` for the first one; the
    timestamp is the host's monotonic clock when that line was drained. Malformed lines are
    skipped and counted in ``bad_lines``.
    """

    def __init__(
        self,
        url: str,
        units: str = "wrench",
        calibration: npt.ArrayLike | None = None,
        baudrate: int = 115200,
        timeout: float = 1.0,
    ):
        self._convert = _Channels(units, calibration)
        self._timeout = timeout
        self._buffer = b""
        self._latest: np.ndarray | None = None
        self._t = math.nan
        self.bad_lines = 0
        self._sock: socket.socket | None = None
        self._serial = None
        if url.startswith("udp://"):
            host, _, port = url[len("udp://"):].rpartition(":")
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.bind((host or "0.0.0.0", int(port)))
            self._sock.setblocking(False)
        else:
            import serial

            self._serial = serial.serial_for_url(url, baudrate=baudrate, timeout=0)

    @property
    def address(self) -> tuple[str, int] | None:
        """The bound UDP address, or None for a serial stream."""
        return self._sock.getsockname() if self._sock else None

    def _receive(self) -> bytes:
        if self._serial is not None:
            return self._serial.read(self._serial.in_waiting or 1)
        chunks = []
        while True:
            try:
                datagram = self._sock.recv(65536)
            except BlockingIOError:
                return b"".join(chunks)
            chunks.append(datagram if datagram.endswith(b"\n") else datagram + b"\n")

    def _drain(self) -> None:
        self._buffer += self._receive()
        *lines, self._buffer = self._buffer.split(b"\n")
        if len(self._buffer) > _MAX_LINE:
            self._buffer = b""
            self.bad_lines += 1
        latest = None
        for line in lines:
            if not line.strip():
                continue
            values = _parse_line(line)
            if values is None:
                self.bad_lines += 1
            else:
                latest = values
        if latest is not None:
            self._latest = self._convert(latest)
            self._t = time.monotonic()

    def read(self) -> tuple[np.ndarray, float]:
        self._drain()
        deadline = time.monotonic() + self._timeout
        while self._latest is None:
            if time.monotonic() > deadline:
                raise TimeoutError(f"no valid line within {self._timeout} s")
            time.sleep(_POLL_S)
            self._drain()
        return self._latest.copy(), self._t

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
        if self._serial is not None:
            self._serial.close()


RUN_LOG_WRENCH = tuple(WRENCH_COLUMNS)
REPLAY_LAYOUTS = ("t + 6 values (7 columns, an optional header), or a run log's t_s and "
                  + ",".join(RUN_LOG_WRENCH))


class ReplaySource:
    """A recorded CSV file: rows of t [s] and six values (volts or wrench), t non-decreasing; or
    a run log (runlog.py), whose t_s and wrench columns fx_N..mz_Nm are replayed.

    A first line that is not numeric is taken as a header; lines starting with '#' are
    comments. read() returns the last row at or before the replay time ``t0 + clock()`` (the
    first row before it, the last after the end), where t0 is the file's first time and
    ``clock`` returns seconds since the replay started (default: the host's monotonic clock;
    pass e.g. ``lambda: plant.time`` to replay in lockstep). The timestamp is the row's t.
    Any other layout is a ValueError naming the expected columns.
    """

    def __init__(
        self,
        path: str | Path,
        units: str = "wrench",
        calibration: npt.ArrayLike | None = None,
        clock: Callable[[], float] | None = None,
    ):
        convert = _Channels(units, calibration)
        try:
            with open(path, encoding="utf-8") as f:
                lines = [(n, ln) for n, ln in enumerate(f, 1)
                         if ln.strip() and not ln.lstrip().startswith("#")]
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a text CSV; expected {REPLAY_LAYOUTS}") from None
        pick, width = list(range(7)), 7
        if lines and not _is_numeric_row(lines[0][1]):
            header = [c.strip() for c in lines.pop(0)[1].split(",")]
            if len(header) != 7 and set(("t_s",) + RUN_LOG_WRENCH) <= set(header):
                if units != "wrench":
                    raise InputError(f"{path}: a run log holds a wrench, not volts: drop "
                                     "--calibration")
                pick = [header.index(c) for c in ("t_s",) + RUN_LOG_WRENCH]
                width = len(header)
            elif len(header) != 7:
                shown = ",".join(header[:8]) + (",..." if len(header) > 8 else "")
                raise InputError(f"{path}: {len(header)} columns ({shown}); expected "
                                 f"{REPLAY_LAYOUTS}")
        if not lines:
            raise InputError(f"{path}: no data rows")
        table = np.empty((len(lines), 7))
        for i, (n, line) in enumerate(lines):
            fields = line.split(",")
            if len(fields) != width:
                raise InputError(f"{path}: line {n} has {len(fields)} columns; expected "
                                 f"{REPLAY_LAYOUTS}")
            try:
                table[i] = [float(fields[j]) for j in pick]
            except ValueError:
                raise InputError(f"{path}: line {n}: not numbers: {line.strip()[:60]!r}") \
                    from None
        if not np.all(np.isfinite(table)) or np.any(np.diff(table[:, 0]) < 0):
            raise InputError(f"{path}: values must be finite and t non-decreasing")
        self.t = table[:, 0]
        self.wrench = convert(table[:, 1:])
        self._clock = clock or _since(time.monotonic())

    def read(self) -> tuple[np.ndarray, float]:
        now = self.t[0] + self._clock()
        i = max(int(np.searchsorted(self.t, now, side="right")) - 1, 0)
        return self.wrench[i].copy(), float(self.t[i])

    def close(self) -> None:
        pass


def _since(start: float) -> Callable[[], float]:
    return lambda: time.monotonic() - start


def _is_numeric_row(line: str) -> bool:
    try:
        [float(f) for f in line.split(",")]
    except ValueError:
        return False
    return True


class VirtualLoadCell:
    """The emulated plant's load cell: its latest measured wrench, stamped with plant time."""

    def __init__(self, plant):
        self.plant = plant

    def read(self) -> tuple[np.ndarray, float]:
        return self.plant.wrench_measured, self.plant.time

    def close(self) -> None:
        pass
