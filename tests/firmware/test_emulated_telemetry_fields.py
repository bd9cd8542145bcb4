"""QH_TELEMETRY's 29 fields, decoded with protocol.py's layout, each hold the value its name
says: the firmware fills the reply by name and its generated packer writes it in protocol.toml's
order, so a field reordered in the toml (and the header regenerated, tests/test_protocol.py
fails while it is stale) still lands where the host reads it. Every field is given a value no
other field of its type has, or an axis test that tells it from its neighbours."""

import pytest

from quadhil import emulator, protocol
from quadhil.board import msp
from test_emulated_board import Board

from msp_frames import request

P = protocol.load()
FLAGS = P.enum("flags")
HOVER = P.raw["controller"]["hover_us"]
IDLE = [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]
TRACKED = {"roll": 111, "pitch": -222, "yaw": 333, "z": -444}  # the state on the setpoint


def hil(seq, **state):
    v = dict(seq=seq, roll=0, pitch=0, yaw=0, p=0, q=0, r=0, x=0, y=0, z=0, vx=0, vy=0, vz=0)
    return request("QH_HIL_STATE", **dict(v, **state))


@pytest.fixture
def board(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin") as emu:
        yield Board(emu)


def test_every_telemetry_field_is_in_its_named_slot(board):
    b, emu = board, board.emu
    for _ in range(4):               # rx_timeout 4: half frames left past the timeout
        emu.uart_write(0, b"$M<\x05\x37")
        b.steps(5)
    bad = bytearray(hil(0))
    bad[-1] ^= 0xFF
    b.steps(1, bytes(bad) * 2)       # rx_bad_crc 2
    b.steps(1, msp.encode(P["SET_RAW_RC"].id, b"\x01") * 3)  # rx_bad_size 3
    cfg = b.ask("QH_CONFIG")
    assert b.ask("QH_SET_CONFIG", **dict(cfg, setpoint_source=2)) == {}  # trajectory: 2
    emu.set_rc(IDLE)
    emu.rc_enable(True)
    b.steps(40, lambda i: hil(i))    # rc_frames
    emu.set_rc([700] + IDLE[1:])     # a pulse below min_us: the frame is bad
    b.steps(25, lambda i: hil(i))    # rc_bad_frames
    emu.set_rc(IDLE)
    b.steps(10, lambda i: hil(i) + (request("QH_ARM", arm=1) if i == 5 else b""))
    b.steps(20)                      # the stream stops: failsafe_count 1
    setpoint = dict(mode=0, x=0, y=0, **TRACKED)
    bad_setpoint = dict(setpoint, mode=9)
    b.steps(10, lambda i: hil(i) + (request("QH_ARM", arm=1) if i == 5 else b"") +
            (request("QH_SETPOINT", **bad_setpoint) if i < 6 else b""))  # rx_bad_value 6
    assert [d for d, cmd, _ in b.parser.feed(emu.uart_read(0)) if cmd == P["QH_SETPOINT"].id] \
        == ["!"] * 6
    assert b.ask("QH_SETPOINT", **setpoint) == {}

    # Each control answers its own axis' error, the others stay put.
    for axis, control in (("roll", "ur"), ("pitch", "up"), ("yaw", "uy"), ("z", "uz")):
        state = dict(TRACKED, **{axis: TRACKED[axis] + (300 if axis != "z" else -200)})
        b.steps(3, lambda i, state=state: hil(100 + i, **state))
        t = b.ask("QH_TELEMETRY")
        moved = {c for c in ("ur", "up", "uy") if t[c] != 0} | ({"uz"} if t["uz"] != HOVER else set())
        assert moved == {control}, (axis, t)

    state = dict(roll=1234, pitch=-2345, yaw=3456, z=-789)
    b.steps(3, lambda i: hil(199 + i, **state))  # the last seq: 201
    t = b.ask("QH_TELEMETRY")
    debug, motors = b.ask("DEBUG")["debug"], b.ask("MOTOR")["motor"]
    assert t["flags"] == (1 << FLAGS["armed"] | 1 << FLAGS["hil_active"] | 1 << FLAGS["rc_live"])
    assert (t["source"], t["setpoint_source"]) == (0, 2)
    assert (t["roll_sp"], t["pitch_sp"], t["yaw_sp"], t["z_sp"]) == (111, -222, 333, -444)
    assert (t["roll"], t["pitch"], t["yaw"], t["z"]) == (1234, -2345, 3456, -789)
    assert t["motor"] == motors[:4] and len(set(t["motor"])) == 4
    assert (t["cycle_us"], t["cycle_max_us"]) == (debug[1], debug[2]) and debug[1] < debug[2]
    assert t["last_seq"] == 201
    assert (t["rx_timeout"], t["rx_bad_crc"], t["rx_bad_size"], t["rx_bad_value"],
            t["failsafe_count"]) == (4, 2, 3, 6, 1)
    assert t["hil_frames"] == 40 + 25 + 10 + 10 + 12 + 3
    s = emu.stats()
    assert t["rc_frames"] > 20 and 5 <= t["rc_bad_frames"] < t["rc_frames"], s
