"""Real-time HIL safety against the emulated board over its pty: no arming without a stable
tare, and a lost load-cell stream disarms the board and ends the run with a clear error."""


import pytest

from quadhil import scenario
from quadhil.loop.realtime import HilError, RealtimeRun
from realtime_fakes import FakeCell, armed

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)


def test_no_arming_without_a_stable_tare(board, tmp_path):
    run = RealtimeRun(board, FakeCell(noise=2.0), scenario.hover(1.0), tmp_path / "a.csv")
    with pytest.raises(HilError, match="not at rest"):
        run.run()
    assert not armed(board)


def test_the_confirmation_comes_after_the_tare_and_a_refusal_never_arms(board, tmp_path):
    cell = FakeCell(noise=0.01)
    asked = []

    def refuse(target):
        asked.append((target, cell.reads, armed(board)))
        raise KeyboardInterrupt("not confirmed")

    run = RealtimeRun(board, cell, scenario.hover(1.0), tmp_path / "c.csv", confirm=refuse)
    with pytest.raises(KeyboardInterrupt):
        run.run()
    (target, reads, was_armed), = asked
    assert target == board.t.name
    assert reads >= run.tare_samples and not was_armed      # tared, not yet armed
    assert not armed(board)


def test_lost_load_cell_stream_disarms(board, tmp_path):
    run = RealtimeRun(board, FakeCell(silent_after=2.5), scenario.hover(5.0), tmp_path / "b.csv")
    with pytest.raises(HilError, match="load-cell stream lost"):
        run.run()
    assert not armed(board)
    assert (tmp_path / "b.csv").stat().st_size > 1000
