"""The config lock on the emulated board: while on, gain, config and trajectory writes are
refused with a message that says why, counted, and the lock survives a power cycle. The key is
the user's (no constant in the repository), wrong keys are counted and slowed, and a lock
cleared behind the host's back is reported at the next connect."""

import json

import pytest

from quadhil import protocol
from quadhil.board import lock as board_lock
from quadhil.cli import main

KEY = "31337"


@pytest.fixture(autouse=True)
def own_record(tmp_path, monkeypatch):
    """Each test's own lock record, not the repository's."""
    monkeypatch.setattr(board_lock, "record_path", lambda: tmp_path / "locks.json")
    monkeypatch.delenv(board_lock.KEY_ENV, raising=False)


def lock(ee, action, capsys, key=KEY):
    assert main(["lock", action, "--json", "--eeprom", str(ee),
                 *([] if action == "status" else ["--key", key])]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_lock_refuses_writes_until_unlocked_and_survives_a_power_cycle(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    assert lock(ee, "status", capsys) == {"locked": False, "refused_writes": 0, "bad_keys": 0,
                                          "wait_ms": 0}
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
        assert c.request("QH_LOCK", {"lock": status, "key": 0}) == {
            "locked": 1, "refused": 3, "bad_keys": 0, "wait_ms": 0}


def test_the_key_is_the_users_and_a_wrong_one_is_counted_and_slowed(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    assert main(["lock", "on", "--eeprom", str(ee)]) == 2            # no key given
    assert "give the lock's key" in capsys.readouterr().err
    lock(ee, "on", capsys)
    from quadhil.board.client import open_target
    from quadhil.board.msp import ErrorFrame
    with open_target("emu", eeprom=ee) as c:
        waits = []
        for guess in range(1, 6):                   # a guesser, as fast as the link goes
            with pytest.raises(ErrorFrame):
                c.request("QH_LOCK", {"lock": board_lock.MODES["off"], "key": guess})
            s = board_lock.status(c)
            waits.append(s["wait_ms"])
            with pytest.raises(ErrorFrame):         # during the wait even the right key fails
                c.request("QH_LOCK", {"lock": board_lock.MODES["off"], "key": int(KEY)})
            c.t.emu.step(round(s["wait_ms"] / 1000 * c.t.emu.frequency) + 16000)
        assert s["bad_keys"] == 5 and s["locked"] == 1
    delay = protocol.load().board["lock_delay_ms"]
    # the status is asked a few ms after the refusal
    assert all(delay * 2 ** n - 20 < w <= delay * 2 ** n for n, w in enumerate(waits)), waits
    assert main(["lock", "off", "--key", "1", "--eeprom", str(ee)]) == 3
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error" in line]
    assert len(errors) == 1 and "a wrong key (1 since boot); the board takes no key for 2" in err


def test_the_repository_holds_no_lock_key():
    assert "lock_key" not in protocol.load().board


def test_a_lock_cleared_outside_quadhil_is_reported_at_the_next_connect(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    lock(ee, "on", capsys)
    data = bytearray(ee.read_bytes())
    data[-1] = 0xFF                                 # avrdude -U eeprom:w:... through the bootloader
    ee.write_bytes(bytes(data))
    assert main(["pid", "get", "--eeprom", str(ee)]) == 0
    err = capsys.readouterr().err
    assert "the config lock this host set is off: it was cleared outside quadhil" in err
    assert main(["pid", "get", "--eeprom", str(ee)]) == 0          # said once
    assert "cleared outside" not in capsys.readouterr().err


def test_every_refusal_on_a_locked_board_names_the_lock(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    lock(ee, "on", capsys)
    traj = tmp_path / "traj.csv"
    traj.write_text("0,0,0,-1,0\n2,1,0,-1,0\n")
    assert main(["traj", "upload", str(traj), "--eeprom", str(ee)]) == 3
    assert "config lock is on" in capsys.readouterr().err
    gains = tmp_path / "gains.json"
    assert main(["pid", "save", str(gains), "--eeprom", str(ee)]) == 0
    assert main(["step", "pitch", "--no-plot", "--eeprom", str(ee), "--gains", str(gains),
                 "--out", str(tmp_path / "run")]) == 1
    err = capsys.readouterr().err
    assert "refused QH_SET_GAINS during set-up: the board's config lock is on" in err


def test_a_refused_tcp_client_is_told_why(tmp_path, capsys):
    import socket
    import threading
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def refuse():                   # as the bridge does with a second client
        for _ in range(3):
            conn, _ = server.accept()
            conn.close()
    threading.Thread(target=refuse, daemon=True).start()
    assert main(["pid", "get", "--target", f"socket://127.0.0.1:{port}"]) == 3
    err = capsys.readouterr().err
    assert "link lost" in err and "serves one client at a time" in err
    server.close()
