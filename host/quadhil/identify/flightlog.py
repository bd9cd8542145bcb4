"""A recorded flight as identification reads it: time, the twelve states (state.py's schema),
and the inputs that drove it - the four motor pulses, or the load cell's wrench when the pulses
are not known (a real board in HIL). Any CSV with those columns works: a `sim` or `hil` run log,
or a motion-capture log that has only states and pulses. Every problem is one line naming the
file, and the line or the columns."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadhil import state
from quadhil.loop.runlog import MOTOR_COLUMNS, WRENCH_COLUMNS
from quadhil.identify import INPUTS
from quadhil.scenario import DOF_LETTERS
from quadhil.errors import InputError

MIN_ROWS = 50           # 0.4 s at the HIL rate: less holds too little motion to fit anything


@dataclass
class FlightLog:
    path: Path
    t: np.ndarray               # (N,) s, strictly increasing
    states: np.ndarray          # (N, 12) state.STATE order
    motors: np.ndarray | None   # (N, 4) us, or None
    wrench: np.ndarray | None   # (N, 6) N, N m, or None
    meta: dict                  # the sidecar, {} without one

    @property
    def rows(self) -> int:
        return len(self.t)

    @property
    def free_dof(self) -> str:
        """The rig the log was flown on: the sidecar's, else every degree of freedom free."""
        dof = self.meta.get("free_dof")
        if isinstance(dof, str) and set(dof) <= set(DOF_LETTERS):
            return dof
        return DOF_LETTERS

    def input_kind(self, wanted: str | None) -> str:
        """motors when the log has every pulse (their replay also models the rotors), else
        wrench; `wanted` insists on one and names what is missing."""
        if wanted is not None and wanted not in INPUTS:
            raise InputError(f"--input {wanted!r}: expected one of {', '.join(INPUTS)}")
        have = {"motors": self.motors is not None, "wrench": self.wrench is not None}
        if wanted is not None:
            if not have[wanted]:
                cols = MOTOR_COLUMNS if wanted == "motors" else WRENCH_COLUMNS
                raise InputError(f"{self.path}: --input {wanted}: no complete columns "
                                 f"{', '.join(cols)}")
            return wanted
        return "motors" if have["motors"] else "wrench"


def _floats(path: Path, header: list[str], rows: list[tuple[int, list[str]]],
            names: list[str], blank_ok: bool) -> np.ndarray | None:
    """The columns `names` as an (N, k) array; None when blank_ok and any cell is blank."""
    idx = [header.index(n) for n in names]
    out = np.empty((len(rows), len(idx)))
    for r, (line, row) in enumerate(rows):
        for c, i in enumerate(idx):
            cell = row[i].strip() if i < len(row) else ""
            if not cell and blank_ok:
                return None
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"{path}: line {line}: column '{names[c]}': {cell!r} is not a "
                                 "finite number")
            out[r, c] = v
    return out


def load(path: str | Path, min_rows: int = MIN_ROWS) -> FlightLog:
    """Read and check a flight log: the time and state columns, at least one input (the motor
    pulses or the wrench, each complete in every row), time strictly increasing, at least
    min_rows rows. The sidecar (LOG.json) is read when there is one."""
    path = Path(path)
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = [h.strip() for h in next(reader, [])]
            rows = [(reader.line_num, row) for row in reader if any(c.strip() for c in row)]
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text CSV file (not UTF-8)") from None
    except csv.Error as e:
        raise InputError(f"{path}: not a CSV file ({e})") from None
    missing = [c for c in ["t_s", *state.COLUMNS] if c not in header]
    if missing:
        raise InputError(f"{path}: missing columns {', '.join(missing)}")
    has = {cols[0]: all(c in header for c in cols) for cols in (MOTOR_COLUMNS, WRENCH_COLUMNS)}
    if not any(has.values()):
        raise InputError(f"{path}: no input columns: need the motor pulses "
                         f"{', '.join(MOTOR_COLUMNS)} or the wrench {', '.join(WRENCH_COLUMNS)}")
    if len(rows) < min_rows:
        raise InputError(f"{path}: {len(rows)} rows, need at least {min_rows}")
    t = _floats(path, header, rows, ["t_s"], False)[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = bad[0] + 1
        raise InputError(f"{path}: line {rows[k][0]}: column 't_s': time {t[k]:g} does not "
                         f"increase (previous {t[k - 1]:g})")
    states = _floats(path, header, rows, state.COLUMNS, False)
    motors = _floats(path, header, rows, MOTOR_COLUMNS, True) if has["m1_us"] else None
    wrench = _floats(path, header, rows, WRENCH_COLUMNS, True) if has["fx_N"] else None
    if motors is None and wrench is None:
        raise InputError(f"{path}: the input columns have blank cells: need every motor pulse "
                         "or every wrench value in each row")
    sidecar = path.with_suffix(".json")
    meta = {}
    if sidecar.is_file():
        try:
            meta = json.loads(sidecar.read_text())
        except (ValueError, UnicodeDecodeError):
            raise InputError(f"{sidecar}: not a JSON sidecar") from None
    return FlightLog(path, t, states, motors, wrench, meta if isinstance(meta, dict) else {})
