"""`quadhil emu`'s virtual board carries the barometer too: over its pty MSP STATUS reports ACC
and BARO, and QH_BARO the resting pressure of the field (the standard atmosphere at its
elevation, with the chip's noise) and a steady stream of samples."""

import time

import pytest

from quadhil.board.client import open_target
from quadhil.vehicle.sensors import FIELD_ELEVATION_M, isa_pressure_pa

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)


def test_the_virtual_board_reads_its_barometer(elf, start_emu):
    link, _ = start_emu("--elf", str(elf), "--duration", "30")
    time.sleep(1.0)     # the firmware's boot and the barometer's first conversions
    with open_target(str(link), timeout=1.0) as c:
        assert c.request("STATUS")["sensors"] == 1 | 2          # ACC | BARO
        first = c.request("QH_BARO")
        time.sleep(1.0)
        later = c.request("QH_BARO")
    assert first["present"] == 1 and later["errors"] == 0
    # a few readings' noise (1.2 Pa RMS each) around the field's pressure
    assert abs(later["pressure"] / 16 - isa_pressure_pa(FIELD_ELEVATION_M)) < 6.0, later
    assert abs(later["temperature"] - 2500) <= 1
    assert 60 <= (later["samples"] - first["samples"]) % 65536 <= 100   # ~89 per second
