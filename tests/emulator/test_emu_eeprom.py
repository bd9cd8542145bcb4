"""EEPROM persistence: loaded at start, saved when the firmware writes, and at close."""

import pytest

from emu_helpers import exchange, run_ms
from quadhil.emulator import Emulator, EmulatorError


def write(emu, addr: int, value: int) -> None:
    assert exchange(emu, 0, bytes([ord("W"), addr & 0xFF, addr >> 8, value]), ms=30) == b"w"


def read(emu, addr: int) -> int:
    return exchange(emu, 0, bytes([ord("R"), addr & 0xFF, addr >> 8]), ms=30)[0]


def test_a_new_file_starts_erased_and_only_a_write_creates_it(fw, tmp_path):
    path = tmp_path / "ee.bin"
    with Emulator(fw["eeprom"], eeprom_path=path) as emu:
        assert read(emu, 10) == 0xFF
    assert not path.exists(), "reading a board created its image"
    with Emulator(fw["eeprom"], eeprom_path=path) as emu:
        write(emu, 10, 0x5A)
    data = path.read_bytes()
    assert len(data) == 4096 and data[10] == 0x5A and data.count(0xFF) == 4095


def test_written_bytes_reach_the_file_while_running(fw, tmp_path):
    path = tmp_path / "ee.bin"
    with Emulator(fw["eeprom"], eeprom_path=path) as emu:
        write(emu, 0, 0x42)
        write(emu, 4095, 0x17)
        data = path.read_bytes()                # saved after the step, not only at close
        assert data[0] == 0x42 and data[4095] == 0x17 and len(data) == 4096
        assert emu.eeprom() == data
        assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]   # no temporary left


def test_the_file_waits_for_the_end_of_a_burst_of_writes(fw, tmp_path):
    # A save is a burst of byte writes: the file is rewritten once it is over, not mid-burst.
    path = tmp_path / "ee.bin"
    with Emulator(fw["eeprom"], eeprom_path=path) as emu:
        for addr in range(5):
            assert exchange(emu, 0, bytes([ord("W"), addr, 0, 0x30 + addr]), ms=5) == b"w"
            assert not path.exists()                    # 5 ms apart: still one burst
        run_ms(emu, 25)
        assert path.read_bytes()[:5] == b"01234"


def test_contents_survive_a_restart(fw, tmp_path):
    path = tmp_path / "ee.bin"
    with Emulator(fw["eeprom"], eeprom_path=path) as emu:
        write(emu, 100, 0xA5)
    with Emulator(fw["eeprom"], eeprom_path=path) as emu:
        assert read(emu, 100) == 0xA5
        assert read(emu, 101) == 0xFF


def test_without_a_file_nothing_is_written(fw, tmp_path):
    with Emulator(fw["eeprom"]) as emu:
        write(emu, 1, 2)
        assert emu.eeprom()[1] == 2
    assert list(tmp_path.iterdir()) == []


def test_wrong_size_file_is_refused_and_left_alone(fw, tmp_path):
    path = tmp_path / "ee.bin"
    path.write_bytes(b"\x01" * 100)
    with pytest.raises(EmulatorError, match="100 bytes; the atmega2560 has 4096"):
        Emulator(fw["eeprom"], eeprom_path=path)
    assert path.read_bytes() == b"\x01" * 100
