"""An EEPROM file the emulator refuses is named with what is wrong with it: its real size
(larger files too, not the bytes a bounded read got), or that it is not a regular file."""

import pytest

from quadhil.emulator import Emulator, EmulatorError


@pytest.mark.parametrize("size", [4095, 4097, 8192, 1 << 20])
def test_a_wrong_size_is_reported_as_the_file_size(fw, tmp_path, size):
    path = tmp_path / "ee.bin"
    path.write_bytes(b"\x01" * size)
    with pytest.raises(EmulatorError, match=f"holds {size} bytes; the atmega2560 has 4096"):
        Emulator(fw["eeprom"], eeprom_path=path)
    assert path.stat().st_size == size         # left alone


@pytest.mark.parametrize("path", ["/dev/null", "{tmp}"])
def test_a_directory_or_device_is_not_an_eeprom_file(fw, tmp_path, path):
    with pytest.raises(EmulatorError, match="is not a regular file"):
        Emulator(fw["eeprom"], eeprom_path=path.format(tmp=tmp_path))


def test_the_bindings_eeprom_size_is_the_emulated_boards(fw):
    from quadhil.emulator import EEPROM_BYTES
    with Emulator(fw["eeprom"]) as emu:
        assert len(emu.eeprom()) == EEPROM_BYTES


def test_a_second_writer_of_an_image_is_refused_naming_the_first(fw, tmp_path):
    import os
    path = tmp_path / "ee.bin"
    with Emulator(fw["eeprom"], eeprom_path=path):
        with pytest.raises(EmulatorError, match=rf"{path} is open for writing by pid "
                                                rf"{os.getpid()} \(.*\): one writer per"):
            Emulator(fw["eeprom"], eeprom_path=path)
    with Emulator(fw["eeprom"], eeprom_path=path):   # released at close
        pass


def test_close_twice_and_from_a_signal_handler_is_harmless(fw, tmp_path):
    import signal
    emu = Emulator(fw["eeprom"], eeprom_path=tmp_path / "ee.bin")
    old = signal.signal(signal.SIGUSR1, lambda *_: emu.close())
    try:
        signal.raise_signal(signal.SIGUSR1)
    finally:
        signal.signal(signal.SIGUSR1, old)
    emu.close()
    emu.__del__()
    with pytest.raises(EmulatorError, match="closed"):
        emu.step(1)
