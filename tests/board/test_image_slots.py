"""The EEPROM image's two config slots as the host reads them (quadhil.board.image.read_slots)
and as the firmware does at boot: the same CRC, the same slot picked, the same config_status;
a command that flies a corrupt image says so in one line and its run record carries it."""

import json

import pytest

from quadhil import protocol
from quadhil.board.client import open_target
from quadhil.board.gains import read_gains, write_gains
from quadhil.board.image import crc16, read_slots
from quadhil.cli import main
from quadhil.pio import firmware_elf_path

EE = protocol.load().raw["eeprom"]
STATUS = {v: k for k, v in protocol.load().enum("config_status").items()}


@pytest.fixture(scope="module")
def elf():
    return firmware_elf_path()


def save_kps(path, elf, *kps):
    with open_target("emu", eeprom=path, elf=elf) as c:
        pitch = read_gains(c)["pitch"]
        for kp in kps:
            write_gains(c, "pitch", {**pitch, "kp": kp})
            c.request("EEPROM_WRITE")


def boot(path, elf):
    with open_target("emu", eeprom=path, elf=elf) as c:
        return STATUS[c.request("QH_BOARD_INFO")["config_status"]], read_gains(c)["pitch"]["kp"]


def flip(path, address):
    data = bytearray(path.read_bytes())
    data[address] ^= 0x10
    path.write_bytes(bytes(data))


def test_the_crc_is_the_firmwares():
    assert crc16(b"123456789") == 0x29B1     # CRC-16/CCITT-FALSE's check value, as fc::crc16


def test_saves_alternate_slots_and_the_later_one_loads(tmp_path, elf):
    ee = tmp_path / "ee.bin"
    save_kps(ee, elf, 101.0)
    one = read_slots(ee.read_bytes())
    assert (one.status, one.pick, one.slots[0].seq, one.slots[1].state) == ("loaded", 0, 1, "empty")
    save_kps(ee, elf, 102.0, 103.0)
    three = read_slots(ee.read_bytes())
    assert (three.status, three.pick, three.slots[0].seq, three.slots[1].seq) == ("loaded", 0, 3, 2)
    assert boot(ee, elf) == ("loaded", 103.0)


@pytest.mark.parametrize("bad", [0, 1])
def test_a_corrupt_slot_flies_the_other_and_host_and_board_agree(tmp_path, elf, bad):
    ee = tmp_path / "ee.bin"
    save_kps(ee, elf, 201.0, 202.0)           # slot 0: 201, slot 1: 202
    flip(ee, bad * EE["slot_bytes"] + EE["slot_header_bytes"] + 20)
    slots = read_slots(ee.read_bytes())
    assert (slots.status, slots.pick) == ("loaded_slot_corrupt", 1 - bad)
    assert boot(ee, elf) == ("loaded_slot_corrupt", 202.0 if bad == 0 else 201.0)
    assert f"config slot {bad} is corrupt" in slots.warning(str(ee))
    flip(ee, (1 - bad) * EE["slot_bytes"] + 3)   # both: the defaults
    slots = read_slots(ee.read_bytes())
    assert (slots.status, slots.pick) == ("defaults_bad_checksum", None)
    assert boot(ee, elf)[0] == "defaults_bad_checksum"
    assert "flies the firmware's defaults" in slots.warning(str(ee))


def test_an_image_of_the_previous_layout_is_named(tmp_path, elf):
    ee = tmp_path / "ee.bin"
    ee.write_bytes(bytes([2]) + b"\x00" * 400 + b"\xff" * (4096 - 401))
    slots = read_slots(ee.read_bytes())
    assert slots.status == "defaults_old_layout" == boot(ee, elf)[0]
    assert f"another layout (version 2, this firmware reads {EE['config_version']})" in slots.warning(str(ee))


def test_step_on_a_corrupt_image_says_what_it_flies_and_records_it(tmp_path, elf, capsys):
    ee = tmp_path / "ee.bin"
    save_kps(ee, elf, 301.0, 302.0)
    flip(ee, EE["slot_bytes"] + EE["slot_header_bytes"] + 20)   # the newer slot, 1
    out = tmp_path / "run"
    capsys.readouterr()
    assert main(["step", "pitch", "--no-plot", "--json", "--out", str(out), "--eeprom",
                 str(ee)]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "corrupt" in line]
    assert err == [f"{ee}: config slot 1 is corrupt (fails its CRC); the board flies slot 0's "
                   "image (save 1)"]
    record = json.loads((out / "step-pitch.json").read_text())
    assert record["gains_source"]["config_status"] == "loaded_slot_corrupt"
    assert record["gains_source"]["config_slot"] == 0
    assert record["gains_source"]["note"] == err[0]
    assert record["gains"]["pitch"]["kp"] == 301.0
