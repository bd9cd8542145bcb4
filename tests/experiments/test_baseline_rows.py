"""The gate's one-sided judgement of a metric: lower is better (the final error by magnitude),
worse by more than the tolerance regresses, better by more improves, None (never settled) is
the worst value; a scenario regresses if any metric does, improves if any does and none
regressed."""

import pytest

from quadhil.experiments import baseline as bl


def row(metric, base, now, tol=0.2):
    return bl.Row("pitch", metric, base, now, tol)


@pytest.mark.parametrize("metric, base, now, change", [
    ("settling_time_s", 2.176, 1.096, "improved"),     # the retune: faster is better
    ("settling_time_s", 2.176, 2.376, "ok"),           # worse by exactly the tolerance
    ("settling_time_s", 2.176, 2.377, "regressed"),
    ("overshoot_pct", 48.01, 9.539, "improved"),
    ("final_error", 0.001, -0.15, "ok"),               # |e| 0.15 <= 0.001 + 0.2
    ("final_error", 0.001, -0.25, "regressed"),
    ("final_error", -0.3, 0.05, "improved"),           # by magnitude: 0.3 -> 0.05
    ("settling_time_s", None, 3.0, "improved"),        # it settles now
    ("settling_time_s", 1.0, None, "regressed"),       # it no longer settles
    ("rise_time_s", None, None, "ok"),
])
def test_one_sided_changes(metric, base, now, change):
    r = row(metric, base, now)
    assert r.change == change and r.ok == (change != "regressed")


def test_the_limit_is_the_worst_passing_value():
    assert row("overshoot_pct", 48.0, 0.0, 2.0).limit == 50.0
    assert row("final_error", -0.3, 0.0, 0.1).limit == pytest.approx(0.4)
    assert row("settling_time_s", None, 1.0).limit is None


def test_a_scenario_is_judged_by_its_worst_metric():
    better, same, worse = row("overshoot_pct", 48, 9), row("rise_time_s", 1, 1), \
        row("settling_time_s", 1, 5)
    assert bl.status(False, (better, same)) == bl.IMPROVED
    assert bl.status(False, (better, worse)) == bl.REGRESSED
    assert bl.status(False, (same,)) == bl.WITHIN
    assert bl.status(True, (same,)) == bl.BIT_IDENTICAL
