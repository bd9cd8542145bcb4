"""The board as a ground tool sees it: MSP STATUS's cycle time is the main loop's measured
period, never 0 once running; ANALOG's vbat is the battery read through the ADC divider, sagging
with motor load; the sensor flags follow what is attached."""

import pytest

from quadhil import emulator, protocol
from test_emulated_board import Board, hil, request

P = protocol.load()
TICK_US = 1e6 / P.raw["controller"]["tick_hz"]


@pytest.fixture
def board(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True) as emu:
        emu.battery_set(12.6, sag_v=1.5)
        yield Board(emu)


def test_status_reports_the_main_loop_period_and_the_imu(board):
    s = board.ask("STATUS")
    # the loop runs once per scheduler tick; the measured average is within a few us of it
    assert abs(s["cycle_time"] - TICK_US) <= 5, s
    assert s["sensors"] & 1     # ACC: the MPU-6050 answered at boot


def test_status_cycle_time_without_an_imu(elf):
    with emulator.Emulator(elf) as emu:
        b = Board(emu)
        s = b.ask("STATUS")
    assert s["cycle_time"] > 0 and s["sensors"] == 0


def test_vbat_is_the_battery_through_the_divider(board):
    # 12.6 V at rest: 0.1 V resolution, the 10-bit ADC's step through the divider is ~0.02 V
    assert board.ask("ANALOG")["vbat"] == 126


def test_vbat_sags_with_motor_load(board):
    board.steps(10, lambda i: hil(i) + (request("QH_ARM", arm=1) if i == 5 else b""))
    hover = P.raw["controller"]["hover_us"]
    assert list(board.emu.motors_us()) == [hover] * 4
    board.steps(20, lambda i: hil(10 + i))      # 160 ms > the 64 ms between battery samples
    load = (hover - 1000) / 1000
    want = round((12.6 - 1.5 * load) * 10)
    assert abs(board.ask("ANALOG")["vbat"] - want) <= 1, want


def test_a_bad_battery_is_refused(elf):
    with emulator.Emulator(elf) as emu:
        with pytest.raises(emulator.EmulatorError, match="battery"):
            emu.battery_set(-1.0)
