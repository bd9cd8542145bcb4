"""One firmware lookup: every way of flying or opening a board names a missing ELF alike, with
one error type (pio.FirmwareNotFound, a FileNotFoundError), and the CLI exits 2 with it."""

import pytest

from quadhil import api, scenario
from quadhil.board.client import open_target
from quadhil.cli import main as cli_main
from quadhil.experiments.tasks import check_elf
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import FirmwareNotFound


def entry_points(elf, tmp_path):
    return {
        "api.run": lambda: api.run(scenario.hover(0.1), elf=elf, out=tmp_path),
        "LockstepRun": lambda: LockstepRun(elf, scenario.hover(0.1), tmp_path / "h.csv"),
        "sweep/tune tasks": lambda: check_elf(elf),
        "emu target": lambda: open_target("emu", elf=elf, eeprom=tmp_path / "ee.bin"),
    }


def test_every_entry_point_raises_the_same_error(tmp_path):
    elf = tmp_path / "missing.elf"
    messages = {}
    for name, call in entry_points(elf, tmp_path).items():
        with pytest.raises(FirmwareNotFound) as e:
            call()
        messages[name] = str(e.value)
    assert set(messages.values()) == {f"firmware ELF {elf} not found: give the path of a built "
                                      f"ELF"}, messages
    assert not list(tmp_path.iterdir()), "a refused run left files behind"


def test_the_cli_exits_2_naming_the_elf(tmp_path, capsys):
    elf = tmp_path / "missing.elf"
    assert cli_main(["step", "x", "--elf", str(elf), "--out", str(tmp_path)]) == 2
    assert f"{elf} not found" in capsys.readouterr().err
