"""The config lock on the emulated board: while on, gain, config and trajectory writes are
refused with a message that says why, counted, and the lock survives a power cycle."""

import json

from quadhil import protocol
from quadhil.cli import main


def lock(ee, action, capsys):
    assert main(["lock", action, "--json", "--eeprom", str(ee)]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_lock_refuses_writes_until_unlocked_and_survives_a_power_cycle(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    assert lock(ee, "status", capsys) == {"locked": False, "refused_writes": 0}
    assert lock(ee, "on", capsys)["locked"] is True
    # Every command below starts a new emulated board from the same EEPROM image.
    assert main(["pid", "set", "roll", "kp=150", "--save", "--eeprom", str(ee)]) == 3
    err = capsys.readouterr().err
    assert "refused QH_SET_GAINS" in err and "config lock is on" in err
    assert main(["config", "set", "failsafe_ms=150", "--eeprom", str(ee)]) == 3
    assert "config lock is on" in capsys.readouterr().err
    assert main(["pid", "get", "--json", "--eeprom", str(ee)]) == 0      # reads still work
    roll_kp = protocol.load().loops[protocol.load().loop_index("roll")]["kp"]
    assert json.loads(capsys.readouterr().out)["loops"]["roll"]["kp"] == roll_kp   # unchanged
    assert lock(ee, "status", capsys)["locked"] is True
    assert lock(ee, "off", capsys)["locked"] is False
    assert main(["pid", "set", "roll", "kp=150", "--save", "--eeprom", str(ee)]) == 0
    capsys.readouterr()
    assert main(["pid", "get", "--json", "--eeprom", str(ee)]) == 0
    assert json.loads(capsys.readouterr().out)["loops"]["roll"]["kp"] == 150.0


def test_the_refusal_count_is_reported(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    lock(ee, "on", capsys)
    from quadhil.board.client import open_target
    from quadhil.board.msp import ErrorFrame
    import pytest
    with open_target("emu", eeprom=ee) as c:
        for _ in range(3):
            with pytest.raises(ErrorFrame):
                c.request("EEPROM_WRITE")
        status = protocol.load().enum("lock")["status"]
        assert c.request("QH_LOCK", {"lock": status, "key": 0}) == {"locked": 1, "refused": 3}
