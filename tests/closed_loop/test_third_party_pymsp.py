"""A second third-party MSP library, pymsp (frames only: its MSPv1 packer and stream processor),
with the payloads decoded by this test's own reading of MultiWii 2.4's layouts (struct formats
written from 2.4's Protocol.cpp, independent of protocol.toml): a ground tool's whole poll
sent back to back to the emulated board, every reply framed and checksummed as pymsp expects,
2.4's defaults read, a setting written and read back.

pymsp is no dependency of the project: it is installed into its own directory and imported from
there."""

import importlib
import struct
import sys

import pytest

from quadhil import emulator
from third_party import install

PYMSP = "pymsp==0.1.0"
STEP = 16_000_000 // 125
# MultiWii 2.4's replies: id -> struct format (little-endian)
LAYOUTS = {
    100: "<BBBI",        # IDENT: version, multitype, msp version, capability
    101: "<HHHIB",       # STATUS: cycle time, i2c errors, sensors, box flags, setting
    102: "<9h",          # RAW_IMU: acc, gyro, mag
    103: "<8H",          # SERVO
    104: "<8H",          # MOTOR
    105: "<8H",          # RC
    108: "<3h",          # ATTITUDE: roll, pitch (0.1 deg), heading (deg)
    109: "<ih",          # ALTITUDE: cm, cm/s
    110: "<BHHH",        # ANALOG: vbat, power meter, rssi, amperage
    111: "<7B",          # RC_TUNING
    112: "<30B",         # PID: ten loops x P, I, D
    114: "<6HIh4B",      # MISC
    115: "<8B",          # MOTOR_PINS
    120: "<" + "HHHB" * 8,  # SERVO_CONF: min, max, middle, rate per servo
    240: "<hh",          # ACC_TRIM
    254: "<4h",          # DEBUG
}


@pytest.fixture(scope="module")
def pymsp(tmp_path_factory):
    path = install(PYMSP, tmp_path_factory.mktemp("pymsp"))
    sys.path.insert(0, str(path))
    try:
        yield importlib.import_module("pymsp.msp")
    finally:
        sys.path.remove(str(path))


@pytest.fixture
def emu(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin") as e:
        for _ in range(40):     # boot
            e.step(STEP)
        e.uart_read(0)
        yield e


def exchange(pymsp, emu, requests, steps):
    """pymsp-packed requests back to back; the replies pymsp's stream processor frames."""
    v1, stream = pymsp.MSPv1(), pymsp.MSPStreamProcessor()
    emu.uart_write(0, b"".join(v1.pack(mid, payload) for mid, payload in requests))
    replies = []
    for _ in range(steps):
        emu.step(STEP)
        replies += [f for f in stream.push_bytes(emu.uart_read(0)) if f is not None]
    return replies


def test_pymsp_frames_a_ground_tools_poll_and_reads_24s_defaults(pymsp, emu):
    ids = list(LAYOUTS) * 2     # 32 requests back to back
    frames = exchange(pymsp, emu, [(i, b"") for i in ids], 20)
    assert [f.message_id for f in frames] == ids
    assert all(f.header == b"$M>" for f in frames)
    seen = {f.message_id: struct.unpack(LAYOUTS[f.message_id], f.payload) for f in frames}
    assert seen[100] == (240, 2, 0, 0)
    assert seen[103] == (1500,) * 7 + (1000,)
    assert seen[111] == (90, 65, 0, 0, 0, 50, 0)
    assert seen[112][15:] == (34, 14, 53, 25, 33, 83, 90, 10, 100, 40, 0, 0, 0, 0, 0)
    assert seen[114][1:4] == (1080, 2000, 1000)   # min throttle (idle), max, min command
    assert seen[115] == (3, 5, 6, 2, 0, 0, 0, 0)
    assert seen[120] == (1020, 2000, 1500, 100) * 8
    assert seen[240] == (0, 0)
    assert seen[254][3] == 0                      # no reply dropped


def test_pymsp_writes_rc_tuning_and_trims_and_reads_them_back(pymsp, emu):
    tuning, trim = (70, 20, 10, 30, 15, 45, 25), (-15, 22)
    acks = exchange(pymsp, emu, [(204, struct.pack("<7B", *tuning)),
                                 (239, struct.pack("<hh", *trim))], 4)
    assert [(f.message_id, f.size) for f in acks] == [(204, 0), (239, 0)]
    frames = exchange(pymsp, emu, [(111, b""), (240, b"")], 4)
    assert struct.unpack(LAYOUTS[111], frames[0].payload) == tuning
    assert struct.unpack(LAYOUTS[240], frames[1].payload) == trim
