"""Reading a (t, y) trace from a CSV log or a measured trace, with errors that name the file,
line and column. Apart from metrics.py, which re-exports it, so that pool workers can read their
runs' logs back without loading the metrics' scipy."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from quadhil import axes
from quadhil.loop.runlog import AXIS_COLUMNS
from quadhil.errors import InputError

TIME_NAMES = ("t_s", "t", "time")


def check_axis(axis: str) -> str:
    if axis not in AXIS_COLUMNS:
        raise InputError(f"unknown axis {axis!r}; expected one of {', '.join(AXIS_COLUMNS)}")
    return axis


def load_trace(path, time_col: str | None = None, value_col: str | None = None,
               axis: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read one (t, y) trace from a CSV with a header row.

    time_col defaults to the first column named t_s, t or time (any case). value_col defaults
    to the axis's state column (runlog.AXIS_COLUMNS) if the file has it, else the first column
    that is not the time column. Rows whose value cell is blank are skipped, because sparse log
    columns (fw_*) are empty between samples; everything else must be a finite number, time must
    strictly increase, and at least 2 rows must remain. Errors name file, line and column."""
    path = Path(path)
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader, [])]
            if reader.line_num == 0:
                raise InputError(f"{path}: line 1: empty file, expected a header row")
            if not any(header):
                raise InputError(f"{path}: line 1: blank, expected a header row")
            tcol = time_col or next((h for h in header if h.lower() in TIME_NAMES), None)
            if tcol is None:
                raise InputError(f"{path}: line 1: no time column named {'/'.join(TIME_NAMES)}"
                                 f" (columns: {', '.join(header)}); choose one with time_col")
            ti = column_index(path, header, tcol)
            if value_col is None and axis is not None:
                state_col = AXIS_COLUMNS[check_axis(axis)][0]
                value_col = state_col if state_col in header else None
            if value_col is None:
                others = [h for h in header if h != tcol]
                if not others:
                    raise InputError(f"{path}: line 1: only the time column '{tcol}', "
                                     "no value column")
                value_col = others[0]
            vi = column_index(path, header, value_col)
            ts, ys, prev = [], [], -math.inf
            for row in reader:
                if not any(c.strip() for c in row):
                    continue
                line = reader.line_num
                tv = parse_cell(path, line, tcol, row, ti)
                if tv <= prev:
                    raise InputError(f"{path}: line {line}: column '{tcol}': time {tv:g} does "
                                     f"not increase (previous {prev:g})")
                prev = tv
                if vi < len(row) and not row[vi].strip():
                    continue
                ts.append(tv)
                ys.append(parse_cell(path, line, value_col, row, vi))
        except csv.Error as e:
            raise InputError(f"{path}: line {reader.line_num}: {e}") from e
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a text CSV file (not UTF-8)") from None
    if len(ts) < 2:
        raise InputError(f"{path}: line {reader.line_num}: column '{value_col}': {len(ts)} rows "
                         "with a value, need at least 2")
    return np.array(ts), np.array(ys)


def column_index(path: Path, header: list[str], name: str) -> int:
    if name not in header:
        raise InputError(f"{path}: line 1: no column '{name}' (columns: {', '.join(header)})")
    return header.index(name)


def parse_cell(path: Path, line: int, name: str, row: list[str], i: int) -> float:
    if i >= len(row):
        raise InputError(f"{path}: line {line}: column '{name}': missing cell "
                         f"(row has {len(row)} cells)")
    try:
        v = float(row[i])
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise InputError(f"{path}: line {line}: column '{name}': {row[i]!r} is not a finite "
                         "number")
    return v


class RunTraces:
    """Columns of a run's log read back where the run flew (a pool or cluster worker), so that
    the caller's metrics do not parse the CSV again: column(name) gives what
    load_trace(log, value_col=name) gives, or raises the ValueError it raised. str() is the
    log's path, as errors name it."""

    def __init__(self, log: str, read: dict) -> None:
        self.log = log
        self.read = read            # column -> (t, y), or the error message reading it gave

    @classmethod
    def of(cls, path, columns, shown_as: str | None = None) -> RunTraces:
        """Read columns from the CSV at path; errors name it shown_as (default: path)."""
        shown = shown_as or str(path)
        read = {}
        for name in columns:
            try:
                read[name] = load_trace(path, value_col=name)
            except ValueError as e:
                read[name] = str(e).replace(str(path), shown)
        return cls(shown, read)

    def column(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        if name not in self.read:
            return load_trace(self.log, value_col=name)
        got = self.read[name]
        if isinstance(got, str):
            raise InputError(got)
        return got

    def __str__(self) -> str:
        return self.log


def column_trace(log, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) of one column of a run log: a CSV path, or the RunTraces read where it flew."""
    if isinstance(log, RunTraces):
        return log.column(name)
    return load_trace(log, value_col=name)


SCALE_LIMIT = 5.0   # a reference moving more than this many steps is in another unit


def check_scale(path, y, axis: str, step: float, named_unit: bool = False) -> None:
    """A reference trace of a step on `axis` whose excursion is more than SCALE_LIMIT times the
    step's size (SI) is refused, naming the likely unit mix-up: a trace in degrees read as
    radians moves 57 times too far."""
    a = axes.get(check_axis(axis))
    swing = float(np.max(np.abs(np.asarray(y, dtype=float) - y[0])))
    if not step or swing <= SCALE_LIMIT * abs(step):
        return
    unit = "rad" if a.is_angle else "m"
    hint = ("is it in degrees? give --reference-unit deg" if a.is_angle and not named_unit
            else f"check the unit of its {a.column} column")
    raise InputError(f"{path}: it moves {swing:.4g} {unit}, {swing / abs(step):.0f} times the "
                     f"{abs(step):.4g} {unit} step: {hint}")
