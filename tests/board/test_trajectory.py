"""quadhil.trajectory: waypoint scaling and validation, the model of the board's playback, and
upload / download / commands against the firmware under the emulator (over MspClient)."""

import math

import pytest

from quadhil import emulator, protocol
from quadhil.board.client import MspClient
from quadhil.board import trajectory as tr
from quadhil.board.trajectory import TrajectoryError, Waypoint

P = protocol.load()
SQUARE = [Waypoint(0.0, 0.0, 0.0, -1.0, 0.0, "linear"),
          Waypoint(2.0, 1.0, 0.0, -1.0, math.pi / 2, "linear"),
          Waypoint(4.0, 1.0, 1.0, -1.0, math.pi, "linear"),
          Waypoint(6.0, 0.0, 1.0, -1.5, -math.pi / 2, "step"),
          Waypoint(8.5, 0.0, 0.0, -0.5, 0.0, "step")]


def test_points_scale_to_the_wire_and_back():
    raw = tr.to_raw(3, Waypoint(1.23, -0.5, 0.25, -1.25, -1.0, "linear"))
    assert raw == dict(index=3, t=123, x=-500, y=250, z=-1250, yaw=-10000,
                       interp=P.enum("interp")["linear"])
    assert P["QH_TRAJ_SET_POINT"].inp.pack(raw)  # fits the message
    back = tr.from_raw(raw)
    assert back == Waypoint(1.23, -0.5, 0.25, -1.25, -1.0, "linear")


@pytest.mark.parametrize("points, match", [
    ([], "at least one"),
    ([Waypoint(i * 0.1) for i in range(tr.MAX_POINTS + 1)], "at most 16"),
    ([Waypoint(1.0), Waypoint(1.0)], "must come after"),
    ([Waypoint(1.0), Waypoint(1.004)], "must come after"),  # the same 10 ms tick
    ([Waypoint(-0.5)], "t = -0.5"),
    ([Waypoint(700.0)], "t = 700"),
    ([Waypoint(0.0, x=40.0)], "x = 40"),
    ([Waypoint(0.0, z=float("nan"))], "z = nan"),
    ([Waypoint(0.0, yaw=3.5)], "yaw = 3.5"),
    ([Waypoint(0.0, interp="cubic")], "interp"),
])
def test_tables_the_board_would_refuse_are_named(points, match):
    with pytest.raises(TrajectoryError, match=match):
        tr.validate(points)


def test_the_playback_model_steps_ramps_and_holds():
    hold = (9.0, 9.0, 9.0, 0.0)
    late = [Waypoint(1.0, z=-1.0, interp="linear"), Waypoint(3.0, z=-2.0)]
    assert tr.setpoint(late, 0.5, hold) == hold                     # before the first point
    assert tr.setpoint(late, 2.0, hold)[2] == pytest.approx(-1.5)   # half way up the ramp
    assert tr.setpoint(late, 99.0, hold)[2] == -2.0                 # the last point held
    x, y, z, yaw = tr.setpoint(SQUARE, 5.0)  # pi -> -pi/2 ramps +pi/2 the short way
    assert (x, y, z) == pytest.approx((0.5, 1.0, -1.25))
    assert yaw == pytest.approx(-3 * math.pi / 4)
    assert tr.setpoint(SQUARE, 7.0) == (0.0, 1.0, -1.5, -math.pi / 2)  # a step point holds


# --- against the firmware under the emulator --------------------------------------------------

@pytest.fixture
def board(tmp_path):
    assert emulator.library_path().exists(), f"{emulator.library_path()} is not built"
    from quadhil.pio import firmware_elf_path, run_pio
    from quadhil.board.transport import EmulatorTransport

    run_pio(["run", "-e", "megaatmega2560"], capture_output=True, text=True)
    client = MspClient(EmulatorTransport(firmware_elf_path(), tmp_path / "ee.bin"))
    yield client
    client.close()


def set_setpoint_source(client, name):
    cfg = client.request("QH_CONFIG")
    client.request("QH_SET_CONFIG", dict(cfg, setpoint_source=P.enum("setpoint_source")[name]))


def test_upload_download_and_the_commands(board):
    assert tr.upload(board, SQUARE) == len(SQUARE)
    back = tr.download(board)
    assert len(back) == len(SQUARE)
    for got, want in zip(back, SQUARE):
        assert got.interp == want.interp
        assert (got.t, got.x, got.y, got.z, got.yaw) == pytest.approx(
            (want.t, want.x, want.y, want.z, want.yaw), abs=1e-4)
    with pytest.raises(TrajectoryError, match="setpoint_source must be 'trajectory'"):
        tr.start(board)
    set_setpoint_source(board, "trajectory")
    assert tr.start(board)["state"] == "running"
    with pytest.raises(TrajectoryError, match="running: stop it first"):
        tr.upload(board, SQUARE[:2])
    s = tr.status(board)
    assert s["state"] == "running" and s["count"] == len(SQUARE) and s["elapsed"] >= 0
    assert tr.stop(board)["state"] == "idle"
    assert tr.upload(board, SQUARE[:2]) == 2
    assert tr.save(board)["count"] == 2
    assert tr.clear(board)["count"] == 0
    assert tr.download(board) == []
