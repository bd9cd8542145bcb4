"""Per-state source selection on the emulated board, with the emulator's MPU-6050 on the I2C bus:
hil = every state from the HIL frame; mocap = roll, pitch and rates from the board's own IMU and
filter, yaw, position and velocity from the frame; onboard = all of the attitude from the IMU,
no frames needed. The source is a QH_CONFIG field, reported in QH_TELEMETRY, kept in EEPROM."""

import math

import pytest

from quadhil import emulator

from test_emulated_board import STEP, Board, P, request

G = 9.80665
SOURCE = P.enum("source")
FLAGS = P.enum("flags")
A = P.scale["angle"]
ROLL = 0.2  # rad, right side down


def frame(seq, roll=0.0, yaw=0.0, z=0.0):
    return request("QH_HIL_STATE", seq=seq & 0xFF, roll=round(roll / A), pitch=0,
                   yaw=round(yaw / A), p=0, q=0, r=0, x=0, y=0, z=round(z / P.scale["pos"]),
                   vx=0, vy=0, vz=0)


@pytest.fixture
def board(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True) as emu:
        # The chip (x forward, z up: body = (x, -y, -z)) at rest, rolled right by ROLL.
        emu.mpu6050_set([0.0, 0.0, 0.0], [0.0, G * math.sin(ROLL), G * math.cos(ROLL)])
        yield Board(emu)


def use(board, source):
    """Switches the state source. The board refolds every loop's gains for the new control
    period (float work, ~17 ms of emulated time) before it acknowledges."""
    cfg = dict(board.ask("QH_CONFIG"), source=SOURCE[source])
    board.emu.uart_write(0, request("QH_SET_CONFIG", **cfg))
    board.steps(5)
    assert (">", P["QH_SET_CONFIG"].id, b"") in board.parser.feed(board.emu.uart_read(0))


def stream(board, n, **state):
    for i in range(n):
        board.emu.step_with_input(STEP, 0, frame(i, **state))


def test_onboard_flies_on_the_imu_alone(board):
    assert board.ask("STATUS")["sensors"] & 1  # the accelerometer is there
    use(board, "onboard")
    reads = board.emu.stats()["mpu6050_reads"]
    board.steps(125)  # 1 s, no HIL frames at all
    assert board.emu.stats()["mpu6050_reads"] - reads == pytest.approx(250, abs=3)
    att = board.ask("ATTITUDE")
    assert att["roll"] == pytest.approx(math.degrees(ROLL) * 10, abs=2)
    assert att["pitch"] == pytest.approx(0, abs=2)
    assert board.ask("QH_ARM", arm=1) == {"armed": 1}
    t = board.ask("QH_TELEMETRY")
    assert t["source"] == SOURCE["onboard"]
    assert t["flags"] & 1 << FLAGS["imu_present"]
    assert t["roll"] * A == pytest.approx(ROLL, abs=0.005)
    assert t["uz"] == P.raw["controller"]["hover_us"]  # no altitude measurement: hover_us
    board.steps(20)
    assert board.ask("QH_TELEMETRY")["flags"] & 1 << FLAGS["armed"]  # no link failsafe


def test_mocap_takes_roll_from_the_imu_and_yaw_and_z_from_the_frame(board):
    use(board, "mocap")
    stream(board, 60, roll=-0.5, yaw=1.0, z=-1.25)
    board.emu.uart_read(0)
    board.emu.step_with_input(STEP, 0, frame(0, roll=-0.5, yaw=1.0, z=-1.25) +
                              request("QH_TELEMETRY"))
    board.emu.step_with_input(STEP, 0, frame(1, roll=-0.5, yaw=1.0, z=-1.25))
    reply = [f for f in board.parser.feed(board.emu.uart_read(0)) if f[1] == P["QH_TELEMETRY"].id]
    t = P["QH_TELEMETRY"].out.unpack(reply[0][2])
    assert t["source"] == SOURCE["mocap"]
    assert t["roll"] * A == pytest.approx(ROLL, abs=0.005)    # the board's own estimate
    assert t["yaw"] * A == pytest.approx(1.0, abs=1e-4)        # telemetered
    assert t["z"] * P.scale["pos"] == pytest.approx(-1.25)     # telemetered
    assert t["flags"] & 1 << FLAGS["hil_active"]
    # The mocap stream stops: the link failsafe applies as with hil.
    board.emu.step_with_input(STEP, 0, request("QH_ARM", arm=1) + frame(2, yaw=1.0))
    stream(board, 3, yaw=1.0)
    assert board.ask("QH_TELEMETRY")["flags"] & 1 << FLAGS["armed"]
    board.steps(20)
    t = board.ask("QH_TELEMETRY")
    assert not t["flags"] & 1 << FLAGS["armed"]
    assert t["flags"] & 1 << FLAGS["failsafe"]


def test_hil_ignores_the_imu_and_the_source_persists(board, elf, tmp_path):
    stream(board, 20, roll=-0.5)
    assert board.ask("ATTITUDE")["roll"] == pytest.approx(-math.degrees(0.5) * 10, abs=1)
    reads = board.emu.stats()["mpu6050_reads"]
    stream(board, 20, roll=-0.5)
    assert board.emu.stats()["mpu6050_reads"] == reads  # not even read: the HIL path's cost
    use(board, "mocap")
    assert board.ask("EEPROM_WRITE") == {}
    board.emu.close()
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True) as emu:
        b = Board(emu)
        assert b.ask("QH_CONFIG")["source"] == SOURCE["mocap"]
        assert b.ask("QH_TELEMETRY")["source"] == SOURCE["mocap"]
