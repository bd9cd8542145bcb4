"""Wrong files and arguments give an EmulatorError that says what is wrong."""

import pytest

from quadhil.emulator import Emulator, EmulatorError


def test_missing_file(tmp_path):
    with pytest.raises(EmulatorError, match="cannot open firmware .*nope.elf: No such file"):
        Emulator(tmp_path / "nope.elf")


def test_not_an_elf(tmp_path):
    path = tmp_path / "firmware.hex"
    path.write_text(":00000001FF\n")
    with pytest.raises(EmulatorError, match="is not an ELF file"):
        Emulator(path)


def test_host_binary():
    with pytest.raises(EmulatorError, match=r"/bin/ls is not AVR firmware \(ELF machine 62"):
        Emulator("/bin/ls")


def test_wrong_mcu(fw):
    with pytest.raises(EmulatorError, match="built for atmega328p; the board is an atmega2560"):
        Emulator(fw["wrongmcu"])


@pytest.mark.parametrize("outputs", [["3C", "3A", "4A"], ["3C", "3A", "4A", "2B"],
                                     ["3C", "3A", "4A", "3D"]])
def test_bad_motor_outputs(fw, outputs):
    with pytest.raises(EmulatorError, match="motor"):
        Emulator(fw["echo"], motor_outputs=outputs)


def test_bad_vcd_signal(fw, tmp_path):
    with pytest.raises(EmulatorError, match='unknown VCD signal "motor9"'):
        Emulator(fw["echo"], vcd_path=tmp_path / "t.vcd", vcd_signals=["motor1", "motor9"])


@pytest.mark.parametrize("keep", [30, 200, 2000, 20000, -1])
def test_a_truncated_elf_is_named_as_such(tmp_path, keep):
    from quadhil.pio import firmware_elf_path
    whole = firmware_elf_path().read_bytes()
    cut = tmp_path / "cut.elf"
    cut.write_bytes(whole[:keep])
    with pytest.raises(EmulatorError, match=f"{cut} is truncated"):
        Emulator(cut)
