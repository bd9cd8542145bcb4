"""The RC receiver on the emulated board: the emulator drives a PPM signal onto PL1 (ICP5,
protocol.toml [rc]) and the firmware decodes it with Timer5 input capture. Decoding (MSP RC),
stick arming and disarming, the AUX1 arm switch, RC as the setpoint source, the RC loss
failsafe and the explicit re-arm it needs, the SET_RAW_RC override on top of the receiver, an
AUX3 trajectory start, and the CPU duty a live receiver adds to HIL streaming."""

import pytest

from quadhil import emulator

from test_emulated_board import F_CPU, MOTOR_MIN, STEP, P, request
from test_emulated_trajectory import Bench

RC = P.raw["rc"]
FLAGS = P.enum("flags")
ARMED, FAILSAFE = 1 << FLAGS["armed"], 1 << FLAGS["failsafe"]
RC_LIVE, TRAJECTORY = 1 << FLAGS["rc_live"], 1 << FLAGS["trajectory"]
IDLE = [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]
ROLL, PITCH, YAW, THROTTLE, AUX1, AUX2, AUX3, AUX4 = range(8)
FRAME_S = RC["frame_us"] * 1e-6
STEP_S = STEP / F_CPU


def sticks(**ch):
    out = list(IDLE)
    for name, v in ch.items():
        out[["roll", "pitch", "yaw", "throttle", "aux1", "aux2", "aux3", "aux4"].index(name)] = v
    return out


class Pilot(Bench):
    def rc(self, channels):
        self.emu.set_rc(channels)

    def flags(self):
        return self.ask_flying("QH_TELEMETRY")["flags"]

    def fly_s(self, seconds):
        self.fly(round(seconds / STEP_S))

    def until(self, cond, seconds):
        """Flies until cond(flags) holds; the emulated seconds it took, or None."""
        start = self.emu.cycle
        while (self.emu.cycle - start) / F_CPU < seconds:
            if cond(self.flags()):
                return (self.emu.cycle - start) / F_CPU
        return None


@pytest.fixture
def pilot(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin") as emu:
        p = Pilot(emu)
        p.rc(IDLE)
        emu.rc_enable(True)
        p.fly(10)
        yield p


def test_ppm_decodes_exactly_and_rc_is_live(pilot):
    values = [1000, 1234, 1500, 1777, 2000, 1100, 1900, 1999]
    pilot.rc(values)
    pilot.fly(40)
    assert pilot.ask("RC")["channel"] == values
    t = pilot.ask_flying("QH_TELEMETRY")
    assert t["flags"] & RC_LIVE
    assert t["rc_frames"] > 10
    assert t["rc_bad_frames"] == 0
    assert pilot.emu.stats()["ppm_frames"] >= t["rc_frames"]


def test_stick_arming_needs_a_one_second_hold_and_stick_disarming(pilot):
    pilot.rc(sticks(yaw=2000))  # throttle low, yaw right
    pilot.fly_s(0.8)
    assert not pilot.flags() & ARMED
    took = pilot.until(lambda f: f & ARMED, 1.0)
    assert took is not None
    pilot.rc(IDLE)
    pilot.fly_s(0.5)
    assert pilot.flags() & ARMED
    pilot.rc(sticks(yaw=1000))  # throttle low, yaw left
    pilot.fly_s(0.8)
    assert pilot.flags() & ARMED
    assert pilot.until(lambda f: not f & ARMED, 1.0) is not None
    assert list(pilot.emu.motors_us()) == [MOTOR_MIN] * 4


def test_aux1_arms_on_its_edge_with_the_throttle_low(pilot):
    pilot.rc(sticks(aux1=2000))
    assert pilot.until(lambda f: f & ARMED, 0.2) is not None
    pilot.rc(sticks(aux1=1000))
    assert pilot.until(lambda f: not f & ARMED, 0.2) is not None
    pilot.rc(sticks(aux1=2000, throttle=1500))  # throttle up: the switch does not arm
    pilot.fly_s(0.3)
    assert not pilot.flags() & ARMED
    assert pilot.ask_flying("BOX")["box"][0] == 1 << 2  # ARM on AUX1 high, MultiWii's bits


def test_rc_flies_the_setpoint_and_its_loss_is_a_failsafe(pilot):
    cfg = pilot.ask("QH_CONFIG")
    assert pilot.ask("QH_SET_CONFIG", **dict(cfg, setpoint_source=1)) == {}
    pilot.rc(sticks(aux1=2000))
    assert pilot.until(lambda f: f & ARMED, 0.2) is not None
    pilot.rc(sticks(aux1=2000, throttle=1500, roll=2000, pitch=1000))
    pilot.fly_s(0.2)
    t = pilot.ask_flying("QH_TELEMETRY")
    assert t["setpoint_source"] == 1
    assert t["z_sp"] == -RC["alt_max"] // 2  # half throttle: half of alt_max, z down
    assert t["roll_sp"] == RC["tilt_max"]     # full right
    assert t["pitch_sp"] == RC["tilt_max"]    # full back: nose up
    assert min(t["motor"]) > MOTOR_MIN
    # The receiver loses its signal: after loss_ms the motors go to minimum and it disarms.
    pilot.emu.rc_enable(False)
    cut = pilot.emu.cycle
    took = pilot.until(lambda f: not f & ARMED, 1.0)
    assert took is not None
    assert RC["loss_ms"] * 1e-3 <= (pilot.emu.cycle - cut) / F_CPU <= RC["loss_ms"] * 1e-3 + 0.1
    assert list(pilot.emu.motors_us()) == [MOTOR_MIN] * 4
    t = pilot.ask_flying("QH_TELEMETRY")
    assert t["flags"] & FAILSAFE
    assert not t["flags"] & RC_LIVE
    assert t["failsafe_count"] == 1
    assert pilot.ask_flying("QH_ARM", arm=1) == "!"  # no RC: no arming with RC flying
    # The signal comes back with the ARM switch still high: it stays disarmed...
    pilot.rc(sticks(aux1=2000))
    pilot.emu.rc_enable(True)
    pilot.fly_s(0.5)
    f = pilot.flags()
    assert f & RC_LIVE and not f & ARMED
    # ...until the switch is cycled: an explicit arm.
    pilot.rc(IDLE)
    pilot.fly_s(0.1)
    pilot.rc(sticks(aux1=2000))
    assert pilot.until(lambda f: f & ARMED, 0.2) is not None
    assert not pilot.flags() & FAILSAFE


def test_set_raw_rc_overrides_the_receiver_then_lapses(pilot):
    pilot.rc(sticks(roll=1400, pitch=1450))
    pilot.fly(5)
    override = [1600, 0, 0, 0, 0, 0, 0, 1800]
    pilot.fly(1, request("SET_RAW_RC", channel=override))
    rc = pilot.ask_flying("RC")["channel"]
    assert rc == [1600, 1450, 1500, 1000, 1000, 1000, 1000, 1800]
    pilot.fly_s(0.2)  # no more overrides: lapsed after 125 ms
    assert pilot.ask_flying("RC")["channel"][ROLL] == 1400


def test_aux3_starts_the_trajectory(pilot):
    cfg = pilot.ask("QH_CONFIG")
    assert pilot.ask("QH_SET_CONFIG", **dict(cfg, setpoint_source=2)) == {}
    for i, (t, z) in enumerate([(0, -500), (100, -1500)]):
        assert pilot.ask("QH_TRAJ_SET_POINT", index=i, t=t, x=0, y=0, z=z, yaw=0, interp=1) == {}
    pilot.rc(sticks(aux3=2000))
    assert pilot.until(lambda f: f & TRAJECTORY, 0.2) is not None
    pilot.fly_s(0.5)
    assert pilot.ask_flying("QH_TELEMETRY")["z_sp"] == pytest.approx(-1000, abs=60)
    pilot.rc(IDLE)
    assert pilot.until(lambda f: not f & TRAJECTORY, 0.2) is not None


def test_a_live_receiver_keeps_hil_streaming_within_budget(pilot):
    """The HIL duty test of test_emulated_board.py, with the receiver's 44 frames/s decoded."""
    pilot.fly(5, request("QH_ARM", arm=1))
    pilot.fly(1, request("QH_SETPOINT", mode=1, x=500, y=-300, z=-1000, yaw=1000, roll=0,
                         pitch=0))
    s0 = pilot.emu.stats()
    pilot.fly(250)
    s1 = pilot.emu.stats()
    duty = 1 - (s1["sleep_cycles"] - s0["sleep_cycles"]) / (s1["cycles"] - s0["cycles"])
    print(f"HIL duty with a live receiver: {duty:.2%}")
    assert duty <= 0.14, f"duty cycle {duty:.1%}"
