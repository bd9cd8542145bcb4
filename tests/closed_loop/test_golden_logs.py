"""Behaviour is pinned by the logs themselves: the CSV logs of the acceptance scenarios, a drag
sweep and a motion-capture run, flown through the CLI, must match golden_logs.json.

Each log is pinned twice. Its flown columns (everything but runlog.TIMING_COLUMNS) by a digest
of the whole table, a digest per column and a short digest per row: a refactor leaves them
identical, and a failure names the columns that moved and prints the first rows that differ.
Its timing columns (the firmware's stopwatch) by a separate digest, in a separate test, so a
change that only makes the firmware faster moves the timing pins and leaves the flown ones
untouched. An intentional change rewrites the file (QUADHIL_UPDATE_GOLDEN=1) and says why in
its commit."""

from __future__ import annotations

import base64
import csv
import hashlib
import json
import os
from pathlib import Path

import pytest

from quadhil.cli import main as cli_main
from quadhil.loop.runlog import TIMING_COLUMNS

GOLDEN = Path(__file__).with_name("golden_logs.json")
ROW_DIGEST_BYTES = 4        # enough to find the first differing row among a few thousand
SHOWN_ROWS = 3

# name -> (CLI arguments, the CSV logs they write); --factory: whatever the default EEPROM image
# holds on this machine, these fly the firmware's defaults
CASES = {
    "hover": (["sim", "--axis", "hover", "--no-plot", "--factory"], ["hover.csv"]),
    "pitch": (["sim", "--axis", "pitch", "--no-plot", "--factory"], ["step-pitch.csv"]),
    "yaw": (["sim", "--axis", "yaw", "--no-plot", "--factory"], ["step-yaw.csv"]),
    "z": (["sim", "--axis", "z", "--no-plot", "--factory"], ["step-z.csv"]),
    "x": (["sim", "--axis", "x", "--no-plot", "--factory"], ["step-x.csv"]),
    "mocap": (["step", "x", "--source", "mocap", "--no-plot", "--factory"], ["step-x.csv"]),
    "sweep": (["sweep", "kx=1,1.5", "--axis", "x", "--jobs", "1", "--quiet", "--no-plot", "--factory"],
              ["kx-1.csv", "kx-1.5.csv", "kx-default.csv"]),
}


def digest(cells) -> hashlib._Hash:
    h = hashlib.sha256()
    for c in cells:
        h.update(c.encode() + b"\0")
    return h


class Pins:
    """A log's pins: the flown table's digest, per column and per row, and the timing digest."""

    def __init__(self, path: Path) -> None:
        with path.open(newline="") as f:
            header, *rows = list(csv.reader(f))
        flown = [i for i, c in enumerate(header) if c not in TIMING_COLUMNS]
        timing = [header.index(c) for c in TIMING_COLUMNS]
        self.header = [header[i] for i in flown]
        self.rows = [[r[i] for i in flown] for r in rows]
        self.flown = digest(self.header + [c for r in self.rows for c in r]).hexdigest()
        self.columns = {name: digest(r[j] for r in self.rows).hexdigest()[:16]
                        for j, name in enumerate(self.header)}
        self.row_digests = [digest(r).digest()[:ROW_DIGEST_BYTES] for r in self.rows]
        self.timing = digest(r[i] for r in rows for i in timing).hexdigest()

    def record(self) -> dict:
        return {"flown": self.flown, "columns": self.columns, "rows": len(self.rows),
                "row_digests": base64.b64encode(b"".join(self.row_digests)).decode()}

    def differences(self, want: dict) -> str:
        """What differs from the pinned record, as the failure message says it."""
        lines = []
        if want["rows"] != len(self.rows):
            lines.append(f"{len(self.rows)} rows, pinned {want['rows']}")
        moved = [c for c in self.header if want["columns"].get(c) != self.columns[c]]
        lines.append(f"columns that differ: {', '.join(moved) or 'none (the header moved)'}")
        pinned = base64.b64decode(want["row_digests"])
        pinned_rows = [pinned[i:i + ROW_DIGEST_BYTES] for i in range(0, len(pinned),
                                                                     ROW_DIGEST_BYTES)]
        first = next((k for k, (a, b) in enumerate(zip(self.row_digests, pinned_rows))
                      if a != b), min(len(self.rows), len(pinned_rows)))
        differ = sum(a != b for a, b in zip(self.row_digests, pinned_rows))
        if first == len(self.rows):
            lines.append("every row matches its pin: the header or the row count moved")
            return "\n".join(lines)
        lines.append(f"first differing row {first + 1} ({differ} of {len(self.rows)} rows differ);"
                     f" now:")
        lines.append("  " + ",".join(self.header))
        lines += ["  " + ",".join(r) for r in self.rows[first:first + SHOWN_ROWS]]
        return "\n".join(lines)


def fly(case: str, tmp_path: Path) -> dict[str, Pins]:
    argv, logs = CASES[case]
    out = tmp_path / case
    assert cli_main([*argv, "--out", str(out)]) == 0
    return {f"{case}/{name}": Pins(out / name) for name in logs}


def golden() -> dict:
    return json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {"flown": {}, "timing": {}}


def update(kind: str, got: dict) -> None:
    pins = golden()
    pins[kind].update(got)
    GOLDEN.write_text(json.dumps(pins, indent=1, sort_keys=True) + "\n")


UPDATING = os.environ.get("QUADHIL_UPDATE_GOLDEN") == "1"


@pytest.fixture(scope="module")
def flights(elf, tmp_path_factory):
    """Each case flown once for both tests (the module runs on one worker)."""
    done: dict[str, dict[str, Pins]] = {}

    def get(case: str) -> dict[str, Pins]:
        if case not in done:
            done[case] = fly(case, tmp_path_factory.mktemp("golden"))
        return done[case]
    return get


@pytest.mark.parametrize("case", sorted(CASES))
def test_flown_columns_match_the_golden_logs(flights, case):
    got = flights(case)
    if UPDATING:
        update("flown", {k: p.record() for k, p in got.items()})
    want = golden()["flown"]
    for name, pins in got.items():
        assert name in want, f"{name} has no pins: run with QUADHIL_UPDATE_GOLDEN=1"
        if pins.flown != want[name]["flown"]:
            pytest.fail(f"the flown columns of {name} changed:\n{pins.differences(want[name])}",
                        pytrace=False)


@pytest.mark.parametrize("case", sorted(CASES))
def test_timing_columns_match_the_golden_logs(flights, case):
    got = flights(case)
    if UPDATING:
        update("timing", {k: p.timing for k, p in got.items()})
    want = golden()["timing"]
    for name, pins in got.items():
        assert pins.timing == want.get(name), (
            f"the firmware's cycle times ({', '.join(TIMING_COLUMNS)}) in {name} changed; if the "
            f"flown columns still match, only the firmware's cost moved: re-pin with "
            f"QUADHIL_UPDATE_GOLDEN=1 and give the cycle figures in the commit")


def test_a_difference_names_the_moved_column_and_the_first_differing_row(tmp_path):
    log = tmp_path / "run.csv"
    rows = [["t_s", "x_m", "fw_cycle_us", "fw_cycle_max_us"]] + [
        [f"{k * 0.008:.3f}", str(k), "224", "228"] for k in range(1, 6)]
    log.write_text("\n".join(",".join(r) for r in rows) + "\n")
    pinned = Pins(log).record()
    rows[3][1] = "9"             # the third data row's x
    rows[5][2] = "230"           # a timing cell: not a flown difference
    log.write_text("\n".join(",".join(r) for r in rows) + "\n")
    now = Pins(log)
    assert now.flown != pinned["flown"]
    message = now.differences(pinned)
    assert "columns that differ: x_m\n" in message
    assert "first differing row 3 (1 of 5 rows differ)" in message
    assert "  0.024,9\n" in message
    rows[3][1] = "3"
    log.write_text("\n".join(",".join(r) for r in rows) + "\n")
    assert Pins(log).flown == pinned["flown"]
