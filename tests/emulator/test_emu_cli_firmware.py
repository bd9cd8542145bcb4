"""A firmware file the emulator refuses is refused by every command that takes --elf before any
work, with the emulator's reason and exit 2 (bad input), not 1 (a failed run) nor a traceback."""

import pytest

from quadhil.cli import main


@pytest.mark.parametrize("command", [["sim"], ["step", "x"], ["sweep", "kx=1,2"],
                                     ["tune", "--axis", "pitch", "--no-write"], ["view"], ["emu"]])
def test_firmware_for_another_mcu_is_bad_input(fw, command, tmp_path, capsys):
    assert main([*command, "--elf", str(fw["wrongmcu"]), "--out", str(tmp_path / "o")]
                if command[0] != "emu" else [*command, "--elf", str(fw["wrongmcu"])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "--elf: " in err and "built for atmega328p; the board is an atmega2560" in err
    assert not (tmp_path / "o").exists()
