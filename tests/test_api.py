"""The public API's edges: a missing firmware, an unopened board, a run without a step."""

import pytest

from quadhil import api, scenario


def test_a_missing_firmware_says_how_to_build_it():
    with pytest.raises(FileNotFoundError, match="quadhil build"):
        api.firmware("no-such-env")


def test_a_board_that_is_not_open_says_so(tmp_path):
    board = api.EmulatedBoard(tmp_path / "ee.bin", elf=tmp_path / "unused.elf")
    with pytest.raises(RuntimeError, match="not open"):
        board.gains()


def test_a_flight_holds_its_log_as_arrays_and_a_hover_has_no_step(tmp_path):
    flight = api.run(scenario.hover(duration=1.0), out=tmp_path)
    assert flight.log == tmp_path / "hover.csv"
    assert len(flight["x_m"]) == len(flight.t) == flight.sidecar["rows"]
    assert flight.sidecar["scenario"] == "hover"
    with pytest.raises(ValueError, match="not a step run"):
        flight.metrics()
