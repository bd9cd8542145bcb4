"""The pytest plugin an installed quadhil registers (entry point pytest11 "quadhil"): fixtures
for a booted emulated board and for closed-loop flights, and assert_flight, whose failure says
which metric broke its limit and where the failing run's plot is.

Loaded into every pytest session of an environment with quadhil installed, so it imports
nothing but pytest until a fixture is used."""

from __future__ import annotations

import itertools

import pytest


@pytest.fixture
def emulated_board(tmp_path):
    """A quadhil.api.EmulatedBoard of the current firmware, booted fresh for the test, its
    EEPROM in tmp_path (blank: factory defaults)."""
    from quadhil.api import EmulatedBoard
    with EmulatedBoard(tmp_path / "eeprom.bin") as board:
        yield board


@pytest.fixture
def closed_loop(tmp_path):
    """fly(scenario, **kw) -> quadhil.api.Flight: quadhil.api.run with the log in tmp_path
    (numbered, so one test may fly the same scenario twice); kw as for run(), whose default
    board is the one the CLI flies (the project's image; factory gains until a save)."""
    from quadhil import api
    n = itertools.count(1)

    def fly(scenario, **kw):
        kw.setdefault("out", tmp_path / f"{next(n):02d}-{scenario.name}.csv")
        return api.run(scenario, **kw)
    return fly


def assert_flight(flight, *, axis: str | None = None, overshoot_pct: float | None = None,
                  settling_time_s: float | None = None, rise_time_s: float | None = None,
                  final_error: float | None = None) -> None:
    """Each given limit is a maximum of the step response on `axis` (default the scenario's):
    overshoot in %, settling and rise time in s (a run that never settles or rises fails, and so
    does a settling limit on a run still oscillating at its end), and
    |final error| in the axis's SI unit (rad or m). On failure the step plot is written beside
    the log and the message names each metric, its value, its limit and the plot."""
    __tracebackhide__ = True
    from quadhil.analysis.metrics import shown
    m = flight.metrics(axis)
    limits = {"overshoot_pct": overshoot_pct, "settling_time_s": settling_time_s,
              "rise_time_s": rise_time_s, f"final_error_{m.unit}": final_error}
    broken = []
    for key, limit in limits.items():
        value = getattr(m, key.removesuffix(f"_{m.unit}"))
        if limit is not None and (value is None or abs(value) > limit):
            broken.append(f"{m.axis} {key} = {shown(m.axis, key, value)}, limit "
                          f"{shown(m.axis, key, limit).lstrip('+')}")
        elif limit is not None and key == "settling_time_s" and m.oscillating:
            swing = shown(m.axis, f"oscillation_{m.unit}", m.oscillation)
            broken.append(f"{m.axis} settling_time_s = {shown(m.axis, key, value)} but it is "
                          f"still oscillating ({swing} over the last second)")
    if broken:
        png = flight.plot(flight.log.with_suffix(".png"), m.axis)
        raise AssertionError("; ".join(broken) + f" (run {flight.log}, plot {png})")
