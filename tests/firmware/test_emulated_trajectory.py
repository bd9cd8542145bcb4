"""The waypoint table on the emulated board, over MSP: upload and read back, start, the board's
own setpoint (QH_TELEMETRY z_sp / yaw_sp) following the table in emulated time while HIL states
stream, the end of the table, save to EEPROM and play again after a reboot from the emulator's
EEPROM file; an EEPROM image of the previous layout loads defaults and says so."""

import struct

import pytest

from quadhil import emulator

from test_emulated_board import F_CPU, STEP, Board, P, hil, request

S = P.scale
ENUM_SOURCE = P.enum("setpoint_source")
CMD = P.enum("traj_cmd")
STATE = P.enum("traj_state")
FLAGS = P.enum("flags")
INTERP = P.enum("interp")
STEP_S = STEP / F_CPU
TICK_S = 1.0 / P.raw["controller"]["tick_hz"]  # the board's clock: the table plays in ticks

# Up 0.5 m at once, ramp to 1 m over a second, step to 2 m and 0.5 rad at 2.5 s, ramp the yaw
# back through zero to -0.5 rad by 3.5 s (times in s, lengths in m, angles in rad).
TABLE = [(0.0, 0.0, 0.0, -0.5, 0.0, "step"),
         (0.5, 0.0, 0.0, -0.5, 0.0, "linear"),
         (1.5, 0.3, -0.2, -1.0, 0.0, "step"),
         (2.5, 0.3, -0.2, -2.0, 0.5, "linear"),
         (3.5, 0.3, -0.2, -2.0, -0.5, "step")]


def raw_point(i, t, x, y, z, yaw, interp):
    return dict(index=i, t=round(t / S["time"]), x=round(x / S["pos"]), y=round(y / S["pos"]),
                z=round(z / S["pos"]), yaw=round(yaw / S["angle"]), interp=INTERP[interp])


def expected(t):
    """z and yaw the table gives t s after the start (SI)."""
    for (t0, _, _, z0, y0, how), (t1, _, _, z1, y1, _) in zip(TABLE, TABLE[1:]):
        if t0 <= t < t1:
            f = (t - t0) / (t1 - t0) if how == "linear" else 0.0
            return z0 + (z1 - z0) * f, y0 + (y1 - y0) * f
    return TABLE[-1][3], TABLE[-1][4]


class Bench(Board):
    def __init__(self, emu):
        super().__init__(emu)
        self.seq = 0

    def fly(self, n, extra=b""):
        """n HIL periods of level, resting states (the frame ahead of any extra request)."""
        for i in range(n):
            self.seq = (self.seq + 1) & 0xFF
            self.emu.step_with_input(STEP, 0, hil(self.seq) + (extra if i == 0 else b""))

    def ask_flying(self, name, **values):
        """A request sent with this period's HIL frame; its reply read after the next period."""
        self.fly(2, request(name, **values))
        frames = [f for f in self.parser.feed(self.emu.uart_read(0)) if f[1] == P[name].id]
        assert len(frames) == 1, frames
        direction, _, payload = frames[0]
        return "!" if direction == "!" else P[name].out.unpack(payload) if P[name].out else {}

    def configure(self, **changes):
        cfg = self.ask("QH_CONFIG")
        cfg.update(changes)
        assert self.ask("QH_SET_CONFIG", **cfg) == {}


def upload(b):
    for i, p in enumerate(TABLE):
        assert b.ask("QH_TRAJ_SET_POINT", **raw_point(i, *p)) == {}


def follow(b, seconds):
    """Telemetry every other period while the table plays: (t since the start, z_sp, yaw_sp,
    flags), the start being the QH_TRAJ_CMD start sent with the first period."""
    status = b.ask_flying("QH_TRAJ_CMD", cmd=CMD["start"])
    assert status["state"] == STATE["running"]
    assert status["count"] == len(TABLE)
    start = b.emu.cycle - 2 * STEP  # the command went in with the first of the two periods
    out = []
    while (b.emu.cycle - start) / F_CPU < seconds:
        t = b.ask_flying("QH_TELEMETRY")
        out.append(((b.emu.cycle - start) / F_CPU, t["z_sp"] * S["pos"],
                    t["yaw_sp"] * S["angle"], t["flags"]))
    return out


def check_follows(samples):
    # The reply leaves in the period after the run that made it: the board's setpoint lags the
    # sample time by one to three periods, and by one tick more when a tick falls between the
    # last bytes of the start command and of the telemetry request (the board counts the
    # table's time from the tick that read the start). Allow the table's change over that.
    lag = 3 * STEP_S + TICK_S
    for t, z, yaw, flags in samples:
        if any(abs(t - row[0]) < lag + 0.002 for row in TABLE[1:]):
            continue  # a step lands somewhere inside the window
        z_lo, z_hi = sorted((expected(t - lag)[0], expected(t)[0]))
        y_lo, y_hi = sorted((expected(t - lag)[1], expected(t)[1]))
        assert z_lo - 0.002 <= z <= z_hi + 0.002, (t, z, expected(t))
        assert y_lo - 0.0005 <= yaw <= y_hi + 0.0005, (t, yaw, expected(t))
        running = t < TABLE[-1][0] - lag
        if running:
            assert flags & 1 << FLAGS["trajectory"], t
        elif t > TABLE[-1][0] + 0.01:
            assert not flags & 1 << FLAGS["trajectory"], t


@pytest.fixture
def eeprom(tmp_path):
    return tmp_path / "eeprom.bin"


def test_upload_read_back_and_refusals(elf, eeprom):
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Bench(emu)
        upload(b)
        for i, p in enumerate(TABLE):
            back = b.ask("QH_TRAJ_POINT", index=i)
            want = raw_point(i, *p)
            assert back == dict(want, count=len(TABLE)), i
        assert b.ask("QH_TRAJ_POINT", index=len(TABLE)) == "!"
        assert b.ask("QH_TRAJ_SET_POINT", **raw_point(7, 9.0, 0, 0, 0, 0, "step")) == "!"
        # the setpoint source is the host's: start refused
        assert b.ask("QH_TRAJ_CMD", cmd=CMD["start"]) == "!"
        status = b.ask("QH_TRAJ_CMD", cmd=CMD["status"])
        assert status == {"state": STATE["idle"], "count": len(TABLE), "segment": 0, "elapsed": 0}


def test_the_setpoint_follows_the_table_then_survives_a_reboot(elf, eeprom):
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Bench(emu)
        b.configure(setpoint_source=ENUM_SOURCE["trajectory"])
        assert b.ask("QH_SETPOINT", mode=0, x=0, y=0, z=0, yaw=0, roll=0, pitch=0) == {}
        upload(b)
        b.fly(10, request("QH_ARM", arm=1))
        b.fly(10)
        assert b.ask_flying("QH_TELEMETRY")["flags"] & 1 << FLAGS["armed"]
        samples = follow(b, TABLE[-1][0] + 0.5)
        check_follows(samples)
        assert len(samples) > 100
        t_end, z_end, yaw_end, flags_end = samples[-1]
        assert z_end == pytest.approx(TABLE[-1][3], abs=0.001)
        assert yaw_end == pytest.approx(TABLE[-1][4], abs=0.0002)
        assert not flags_end & 1 << FLAGS["trajectory"]
        status = b.ask_flying("QH_TRAJ_CMD", cmd=CMD["status"])
        assert status["state"] == STATE["finished"]
        assert status["segment"] == len(TABLE) - 1
        # Saving is refused armed; disarmed it writes the whole config image.
        assert b.ask_flying("QH_TRAJ_CMD", cmd=CMD["save"]) == "!"
        b.fly(2, request("QH_ARM", arm=0))
        assert b.ask_flying("QH_TRAJ_CMD", cmd=CMD["save"])["count"] == len(TABLE)
        b.fly(5)
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Bench(emu)
        info = b.ask("QH_BOARD_INFO")
        assert info["config_status"] == P.enum("config_status")["loaded"]
        assert info["config_version"] == 3
        assert b.ask("QH_CONFIG")["setpoint_source"] == ENUM_SOURCE["trajectory"]
        for i, p in enumerate(TABLE):
            assert b.ask("QH_TRAJ_POINT", index=i) == dict(raw_point(i, *p), count=len(TABLE))
        b.fly(10, request("QH_ARM", arm=1))
        check_follows(follow(b, 2.0))
        # stop half way: the board holds the point it stopped at
        b.ask_flying("QH_TRAJ_CMD", cmd=CMD["stop"])
        held = b.ask_flying("QH_TELEMETRY")
        b.fly(50)
        later = b.ask_flying("QH_TELEMETRY")
        assert later["z_sp"] == held["z_sp"]
        assert not later["flags"] & 1 << FLAGS["trajectory"]


def test_an_image_of_the_previous_layout_loads_defaults_and_says_so(elf, eeprom):
    # Layout 1: version byte, QH_CONFIG of 12 bytes, six loops x five floats, checksum.
    sys_v1 = struct.pack("<HBBHHHH", 150, 0, 1, 1000, 1080, 2000, 1314)
    gains = b"".join(struct.pack("<5f", lp["kp"] + 1, lp["ki"], lp["kd"], lp["i_limit"],
                                 lp["out_limit"]) for lp in P.loops)
    body = bytes([1]) + sys_v1 + gains
    image = body + bytes([(0x55 + sum(body)) & 0xFF])
    eeprom.write_bytes(image + b"\xff" * (4096 - len(image)))
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Bench(emu)
        info = b.ask("QH_BOARD_INFO")
        assert info["config_status"] == P.enum("config_status")["defaults_old_layout"]
        assert b.ask("QH_CONFIG")["failsafe_ms"] == P.raw["link"]["failsafe_ms"]
        assert b.ask("QH_GAINS", loop=0)["kp"] == P.loops[0]["kp"]
        assert b.ask("QH_TRAJ_CMD", cmd=CMD["status"])["count"] == 0
