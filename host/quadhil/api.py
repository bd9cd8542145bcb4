"""The public Python API: locate the firmware, talk to an emulated board, fly a scenario in the
deterministic closed loop and judge the flight. Everything else in the package may change; these
names keep their meaning (docs/api.md).

Units are SI throughout (s, m, rad, z down) unless a name says otherwise (overshoot_pct)."""

from __future__ import annotations

import hashlib
import json
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from quadhil import axes, pio
from quadhil.scenario import Scenario
from quadhil.errors import InputError

__all__ = ["EmulatedBoard", "Flight", "StepMetrics", "compare", "firmware", "run"]


def firmware(env: str = "megaatmega2560") -> Path:
    """The built firmware ELF of PlatformIO environment `env`; pio.FirmwareNotFound (a
    FileNotFoundError saying how to build it) when it is missing."""
    return pio.firmware_elf(env=env)


class EmulatedBoard:
    """The firmware booted under the emulator with its EEPROM in the file `eeprom` (created
    blank if missing: factory defaults), reached over MSP through the same board layer the
    `quadhil pid` / `quadhil config` commands use. A context manager; save() writes the EEPROM
    file at once, so run(board=...) flies what was saved."""

    def __init__(self, eeprom: str | Path, elf: str | Path | None = None) -> None:
        self.eeprom = Path(eeprom)
        self.elf = Path(elf) if elf is not None else firmware()
        self._client = None

    def open(self) -> "EmulatedBoard":
        from quadhil.board.client import open_target     # loads the emulator library
        if self._client is None:
            self._client = open_target("emu", eeprom=self.eeprom, elf=self.elf)
        return self

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> "EmulatedBoard":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def client(self):
        """The board's MspClient, for any request of docs/protocol.md."""
        if self._client is None:
            raise RuntimeError("the board is not open: use `with EmulatedBoard(...)` or open()")
        return self._client

    def gains(self) -> dict[str, dict[str, float]]:
        """Every loop's gains: loop -> {kp, ki, kd, i_limit, out_limit} (protocol.toml units)."""
        from quadhil.board.gains import read_gains
        return read_gains(self.client)

    def set_gains(self, loop: str, **gains: float) -> dict[str, float]:
        """Change some gains of one loop (range-checked, written, read back); returns the loop's
        gains now. Held until reset unless save() is called."""
        from quadhil.board import gain_file
        from quadhil.board.gains import write_gains
        new = {**self.gains()[loop],
               **{k: gain_file.check_gain(loop, k, v) for k, v in gains.items()}}
        write_gains(self.client, loop, new)
        return new

    def config(self) -> dict:
        """The board's configuration (QH_CONFIG), source and setpoint_source by name."""
        from quadhil.board.config import named
        return named(self.client.request("QH_CONFIG"))

    def set_config(self, **settings: str | int) -> dict:
        """Set config fields (source="mocap", setpoint_source="rc", ...), verified by reading
        them back; returns the config now."""
        from quadhil.board.config import apply_settings
        want = apply_settings(self.client.request("QH_CONFIG"),
                              [f"{k}={v}" for k, v in settings.items()])
        self.client.request("QH_SET_CONFIG", want)
        got = self.client.request("QH_CONFIG")
        if got != want:
            raise RuntimeError(f"the board reports config {got} after QH_SET_CONFIG {want}")
        return self.config()

    def save(self) -> None:
        """Persist gains and config in the board's EEPROM (EEPROM_WRITE)."""
        self.client.request("EEPROM_WRITE")
        self.client.t.emu.eeprom_flush()


@dataclass(frozen=True)
class StepMetrics:
    """A step response's figures. final_error, settling_band, oscillation and rmse are in `unit`
    (rad or m, the run log's SI units, z down); times in s. rmse, r and fmed_hz are against a
    reference trace after the paper's preprocessing (analysis.metrics.compare), None without
    one."""
    axis: str
    unit: str
    overshoot_pct: float
    settling_time_s: float | None       # None: not settled by the end of the run
    settling_band: float
    rise_time_s: float | None           # 10-90 %; None: never reached 90 %
    final_error: float
    oscillation: float                  # peak-to-peak about the trend over the last second
    oscillating: bool                   # oscillation above 2 % of the step: not really settled
    rmse: float | None = None
    r: float | None = None
    fmed_hz: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)


class Flight:
    """One closed-loop run: its log's columns as numpy arrays (flight["x_m"], blank cells NaN),
    the sidecar dict and the log's path."""

    def __init__(self, log: str | Path) -> None:
        self.log = Path(log)
        data = np.genfromtxt(self.log, delimiter=",", names=True, dtype=float)
        self.columns: dict[str, np.ndarray] = {n: np.atleast_1d(data[n]) for n in data.dtype.names}
        self.sidecar: dict = json.loads(self.log.with_suffix(".json").read_text())

    def __getitem__(self, column: str) -> np.ndarray:
        return self.columns[column]

    @property
    def t(self) -> np.ndarray:
        """Time since release, s."""
        return self.columns["t_s"]

    @property
    def sha256(self) -> str:
        """The log's hash: equal inputs give equal hashes (lockstep is deterministic)."""
        return hashlib.sha256(self.log.read_bytes()).hexdigest()

    @property
    def step_axis(self) -> str | None:
        return self.sidecar.get("step_axis")

    def _axis(self, axis: str | None) -> axes.Axis:
        name = axis or self.step_axis
        if name is None:
            raise InputError(f"{self.log}: not a step run; name the axis")
        return axes.get(name)

    def metrics(self, axis: str | None = None, reference=None) -> StepMetrics:
        """The step response on `axis` (default the scenario's step axis), from the step
        command to the end of the run; with a reference (a Flight, a (t, y) trace in SI or a
        CSV path readable by analysis.metrics.load_trace) also RMSE, R and f_med."""
        from quadhil.analysis.metrics import si_unit, step_metrics
        ax = self._axis(axis)
        u = si_unit(ax.name)
        m = step_metrics(self.log, ax.name)
        extra = {}
        if reference is not None:
            c = compare(self, reference, ax.name)
            extra = {"rmse": c.rmse, "r": c.r, "fmed_hz": c.fmed_a_hz}
        return StepMetrics(axis=ax.name, unit=u, overshoot_pct=m["overshoot_pct"],
                           settling_time_s=m["settling_time_s"],
                           settling_band=m[f"settling_band_{u}"], rise_time_s=m["rise_time_s"],
                           final_error=m[f"final_error_{u}"],
                           oscillation=m[f"oscillation_{u}"], oscillating=m["oscillating"],
                           **extra)

    def trace(self, axis: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t, y) of the axis's state column, SI."""
        return self.t, self.columns[self._axis(axis).column]

    def plot(self, out_png: str | Path, axis: str | None = None, reference=None) -> Path:
        """A PNG of the step on `axis`: actual, desired and an optional reference CSV."""
        from quadhil.analysis.plot import step_plot
        return step_plot(self.log, self._axis(axis).name, out_png, reference)


def _trace(x, axis: str):
    from quadhil.analysis.metrics import load_trace
    if isinstance(x, Flight):
        return x.trace(axis)
    if isinstance(x, (str, Path)):
        return load_trace(x, axis=axis)
    return x


def compare(a, b, axis: str):
    """The paper's comparison of two step responses on `axis` (analysis.metrics.Comparison:
    rmse in rad or m, r, overshoots, f_med in Hz), each a Flight, a (t, y) trace in SI or a CSV
    path. The target is a's final setpoint when a is a Flight."""
    from quadhil.analysis import metrics
    target = float(a[axes.get(axis).setpoint_column][-1]) if isinstance(a, Flight) else None
    return metrics.compare(_trace(a, axis), _trace(b, axis), axis, target=target)


def run(scenario: Scenario, *, board=None, gains: dict[str, dict[str, float]] | None = None,
        params: dict[str, float] | None = None, source: str | None = None,
        out: str | Path | None = None, elf: str | Path | None = None) -> Flight:
    """Fly `scenario` in the emulated closed loop (deterministic lockstep) and return the Flight.

    board: an EmulatedBoard (its EEPROM file as last saved) or a board.image.BoardImage;
    default the project's emulated board image, as the CLI flies it (board.image.default_board:
    factory gains until something saved to it). gains: loop -> {gain: value} written at boot on
    top of the board's (partial allowed). params: plant parameters (vehicle.plant; e.g.
    kx). source: the state source ("hil", "mocap", "onboard"; None leaves the board's). out:
    the log's CSV path, or a directory for <scenario name>.csv (default a new temporary
    directory). elf: default firmware()."""
    from quadhil.board.image import default_board, from_eeprom
    from quadhil.loop.lockstep import LockstepRun
    if isinstance(board, EmulatedBoard):
        board = from_eeprom(board.eeprom)
    if out is None:
        out = Path(tempfile.mkdtemp(prefix="quadhil-flight-"))
    out = Path(out)
    log = out if out.suffix == ".csv" else out / f"{scenario.name}.csv"
    result = LockstepRun(elf or firmware(), scenario, log, board=board or default_board(), gains=gains,
                         plant_params=params, source=source).run()
    return Flight(result.log)
