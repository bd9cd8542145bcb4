"""docs/msp.md's table, command by command, on the firmware under the emulator: every MultiWii
2.4 command gets 2.4's reply (direction and payload size; a set its empty ack, SET_RAW_RC
none), a read carrying a payload is answered as without, and every id 2.4's default build
refuses is refused. The sizes are protocol.toml's `mw` entries (2.4's); what each reply holds is
pinned by test_msp_handler.cpp and test_emulated_multiwii.py."""

import pytest

from quadhil import emulator, protocol
from quadhil.board import msp
from test_emulated_board import Board

P = protocol.load()
MW = {m["name"]: m["mw"] for m in P.raw["message"] if "mw" in m}
BOXES = len(P["BOXNAMES"].text.rstrip(";").split(";"))


def mw_size(name):
    size = MW[name]["size"]
    if isinstance(size, int):
        return size
    if size.endswith("per box"):
        return int(size.split()[0]) * BOXES
    return len(P[name].text)  # BOXNAMES: its boxes' names


@pytest.fixture(scope="module")
def board(elf, tmp_path_factory):
    path = tmp_path_factory.mktemp("conformance") / "eeprom.bin"
    with emulator.Emulator(elf, eeprom_path=path) as emu:
        yield Board(emu)


def exchange(board, cmd, payload=b"", steps=4):
    board.emu.uart_write(0, msp.encode(cmd, payload))
    board.steps(steps)
    return [(d, len(p)) for d, c, p in board.parser.feed(board.emu.uart_read(0)) if c == cmd]


def set_payload(board, name):
    """A valid request of 2.4's size: the current values where a read returns them."""
    get = {"SET_RAW_RC": "RC"}.get(name, name.removeprefix("SET_"))
    if get != name and get in MW:
        board.emu.uart_write(0, msp.encode(P[get].id))
        board.steps(2)
        frames = [p for d, c, p in board.parser.feed(board.emu.uart_read(0)) if c == P[get].id]
        return frames[0]
    return bytes(mw_size(name))


@pytest.mark.parametrize("name", sorted(MW, key=lambda n: P[n].id))
def test_each_multiwii_command_gets_24s_reply(board, name):
    m = P[name]
    if m.reply == "data":
        assert exchange(board, m.id) == [(">", mw_size(name))]
        assert exchange(board, m.id, b"\x01\x02\x03") == [(">", mw_size(name))]  # ignored
    elif name == "SET_RAW_RC":
        assert exchange(board, m.id, set_payload(board, name)) == []
    else:  # a set: acked, empty
        assert exchange(board, m.id, set_payload(board, name), steps=6) == [(">", 0)]


@pytest.mark.parametrize("name", sorted(P.raw["multiwii_refused"]))
def test_what_24s_default_build_refuses_is_refused(board, name):
    mid = P.raw["multiwii_refused"][name][0]
    assert all(m.id != mid for m in P.messages.values())
    assert exchange(board, mid) == [("!", 0)]
