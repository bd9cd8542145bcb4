"""The run log's time column keeps every 8 ms step distinct, however long the run (the hour-long
soak found 6 significant digits merging steps after 1000 s)."""

import csv

import pytest

from quadhil.loop.runlog import COLUMNS, RunLog


def test_time_stamps_stay_distinct_past_a_thousand_seconds(tmp_path):
    dt = 0.008
    ks = [0, 1, 125, 124_999, 125_000, 125_001, 125_002, 450_000, 1_000_000]
    with RunLog(tmp_path / "a.csv", {}) as log:
        for k in ks:
            log.row([k * dt + dt] + [0.0] * (len(COLUMNS) - 1))
    with open(tmp_path / "a.csv", newline="") as f:
        times = [row[0] for row in list(csv.reader(f))[1:]]
    assert times[:3] == ["0.008", "0.016", "1.008"]        # short runs: as before
    assert [float(t) for t in times] == pytest.approx([k * dt + dt for k in ks], rel=1e-12)
    assert len(set(times)) == len(times)
