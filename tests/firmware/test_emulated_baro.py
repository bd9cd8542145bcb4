"""The firmware's MS5611 driver on the emulated chip: it reads the PROM at boot and compensates
with the coefficients it read (another part's too), a PROM failing its CRC-4 leaves the board
without a barometer, it converts pressure and temperature without errors, and its compensated
readings (QH_BARO) are what the host set, to the datasheet's resolution; the STATUS sensors
carry BARO. Started without the chip the board boots, reports no BARO and reads nothing."""

import pytest

from quadhil import emulator, protocol
from test_emulated_board import Board

P = protocol.load()
SENSOR_ACC, SENSOR_BARO = 1, 2
RESOLUTION_PA = 1.2     # the MS5611's at OSR 4096 (0.012 mbar RMS)


@pytest.fixture
def board(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True,
                           ms5611=True) as emu:
        yield Board(emu)


def test_boot_finds_the_chip_and_its_prom(board):
    assert board.ask("STATUS")["sensors"] == SENSOR_ACC | SENSOR_BARO
    r = board.ask("QH_BARO")
    assert r["present"] == 1 and r["errors"] == 0


@pytest.mark.parametrize("pressure, temp_c", [(101325.0, 25.0), (100009.4, 20.07),
                                              (89874.6, 10.5), (108000.2, -5.0),
                                              (70000.9, 40.0)])
def test_readings_are_what_the_host_set(board, pressure, temp_c):
    board.emu.ms5611_set(pressure, temp_c)
    board.steps(25)     # 200 ms: two temperature conversions, then pressures at it
    r = board.ask("QH_BARO")
    assert abs(r["pressure"] / 16 - pressure) <= RESOLUTION_PA, r
    assert abs(r["temperature"] - temp_c * 100) <= 1, r
    assert r["errors"] == 0


def test_samples_arrive_at_the_conversion_rate(board):
    before = board.ask("QH_BARO")["samples"]
    board.steps(125)    # 1 s
    after = board.ask("QH_BARO")["samples"]
    # 10 ms per conversion, one temperature per eight pressures: 88.9 pressures per second
    assert 85 <= (after - before) % 65536 <= 92, (before, after)


# another part's calibration (a CRC-4 that checks out): the driver compensates with what it read
OTHER_PROM = [0x0042, 46372, 43981, 29059, 27842, 31553, 28165, 0x3a73]


@pytest.fixture
def other_part(elf, tmp_path):
    def start(prom):
        emu = emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True,
                                ms5611=True)
        emu.ms5611_prom_set(prom)
        return emu
    return start


def test_the_driver_compensates_with_the_prom_it_read(other_part):
    with other_part(OTHER_PROM) as emu:
        emu.ms5611_set(97000.4, 31.5)
        b = Board(emu)
        b.steps(25)
        r = b.ask("QH_BARO")
    assert r["present"] == 1
    assert abs(r["pressure"] / 16 - 97000.4) <= RESOLUTION_PA, r
    assert abs(r["temperature"] - 3150) <= 1, r


def test_a_prom_failing_its_crc_leaves_the_board_without_a_barometer(other_part):
    with other_part([*OTHER_PROM[:7], OTHER_PROM[7] ^ 0x1]) as emu:
        b = Board(emu)
        assert b.ask("STATUS")["sensors"] == SENSOR_ACC
        assert b.ask("QH_BARO")["present"] == 0
        assert emu.stats()["ms5611_conversions"] == 0     # never polled


def test_without_the_chip_no_baro_and_nothing_read(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True) as emu:
        b = Board(emu)
        assert b.ask("STATUS")["sensors"] == SENSOR_ACC
        assert b.ask("QH_BARO") == {"present": 0, "pressure": 0, "temperature": 0,
                                    "samples": 0, "errors": 0}
        b.steps(50)
        assert abs(b.ask("STATUS")["cycle_time"] - 1000) <= 5   # the loop runs on
