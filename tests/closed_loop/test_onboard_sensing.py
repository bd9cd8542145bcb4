"""The flight firmware on its own sensors: the emulated MPU-6050 fed every 8 ms step from the
plant (host/quadhil/sensors.py), the firmware in source onboard or mocap. Its I2C driver (twi_bus) must
find the chip, read it at 250 Hz, and its attitude estimator must see the plant's attitude,
which checks the mounting rotation (sensor = R_MOUNT @ body) against the firmware's axes."""

import math

import numpy as np
import pytest

from quadhil.board import msp
from quadhil import protocol, scenario
from quadhil.emulator import Emulator
from quadhil.loop.hil_frame import HilFrameEncoder
from quadhil.loop.lockstep import LockstepRun
from quadhil.vehicle.plant import make_plant
from quadhil.vehicle.sensors import ImuModel

P = protocol.load()
DT = 1.0 / P.raw["link"]["hil_rate_hz"]
SOURCES = P.enum("source")
ACC_1G = 512                    # MultiWii's RAW_IMU accelerometer scale (the +-8 g range >> 3)
GYRO_PER_DPS = 16.4 / 4         # RAW_IMU gyro: the +-2000 deg/s range >> 2


def request(name, **values):
    m = P[name]
    return msp.encode(m.id, m.inp.pack(values) if m.inp else b"")


class Bench:
    """The board on the stand: the plant held by its DOF mask (free_dof), the MPU-6050 fed from
    it, the HIL stream running (source mocap takes yaw and position from it)."""

    def __init__(self, elf, source: str, free_dof: str = "", plant_params: dict | None = None,
                 eeprom_path=None):
        self.emu = Emulator(elf, mpu6050=True, eeprom_path=eeprom_path)
        self.plant = make_plant(scenario.hover(1.0, free_dof=free_dof), DT, plant_params or {})
        self.imu = ImuModel()
        self.encoder = HilFrameEncoder()
        self.parser = msp.FrameParser()
        self.cycles = round(DT * self.emu.frequency)
        self.steps(round(0.3 / DT))                  # boot
        self.emu.uart_read(0)
        cfg = self.ask("QH_CONFIG")
        assert self.ask("QH_SET_CONFIG", **{**cfg, "source": SOURCES[source]}) == {}

    def steps(self, n: int) -> None:
        """n steps of 8 ms; the rotors stand still (the firmware is never armed here)."""
        for _ in range(n):
            gyro, acc = self.imu.from_state(self.plant.plant.state)
            self.emu.mpu6050_set(gyro, acc)
            frame = self.encoder.encode(self.plant.state_vector())
            self.emu.step_with_input(self.cycles, 0, frame)
            self.plant.step(np.full(4, 1000.0), DT)

    def ask(self, name, **values):
        """One request and its reply, within 10 steps."""
        self.emu.uart_write(0, request(name, **values))
        for _ in range(10):
            self.steps(1)
            frames = [f for f in self.parser.feed(self.emu.uart_read(0)) if f[1] == P[name].id]
            if frames:
                break
        assert len(frames) == 1 and frames[0][0] == ">", frames
        return P[name].out.unpack(frames[0][2]) if P[name].out else {}

    def attitude_deg(self) -> tuple[float, float, float]:
        a = self.ask("ATTITUDE")
        return a["roll"] / 10, a["pitch"] / 10, a["heading"]

    def tilt(self, yaw=0.0, pitch=0.0, roll=0.0) -> None:
        self.plant.plant.reset(ypr=np.radians([yaw, pitch, roll]))


@pytest.fixture(params=["onboard", "mocap"])
def bench(request, elf):
    b = Bench(elf, request.param)
    yield b
    b.emu.close()


def test_the_firmware_finds_the_chip_and_reads_1g_up_at_rest(bench):
    assert bench.ask("STATUS")["sensors"] & 1          # ACC present
    bench.steps(50)
    raw = bench.ask("RAW_IMU")
    assert abs(raw["acc"][0]) <= 1 and abs(raw["acc"][1]) <= 1
    assert abs(raw["acc"][2] - ACC_1G) <= 1            # +1 g on the chip's z (up) axis
    assert raw["gyro"] == [0, 0, 0]
    assert bench.ask("QH_TELEMETRY")["flags"] & 1 << P.enum("flags")["imu_present"]
    assert bench.emu.stats()["mpu6050_reads"] >= 0.4 * 250 * 0.9   # 250 Hz from the moment
    assert bench.ask("STATUS")["i2c_errors"] == 0


def test_level_at_rest_within_1_deg(bench):
    bench.steps(round(2.0 / DT))
    roll, pitch, _ = bench.attitude_deg()
    assert abs(roll) <= 1.0 and abs(pitch) <= 1.0


@pytest.mark.parametrize("yaw, pitch, roll", [(0, 0, 10), (0, 10, 0), (0, -5, -10), (40, 0, 10)])
def test_follows_a_held_tilt_within_2_deg(bench, yaw, pitch, roll):
    bench.steps(round(0.5 / DT))
    bench.tilt(yaw, pitch, roll)
    # A jump the gyro never saw: the estimator's pull and bias integral (a double pole at
    # 0.2 /s) leave (1 + 0.2 t) e^(-0.2 t) of it, under 1 deg of 10 after 20 s.
    bench.steps(round(20.0 / DT))
    est_roll, est_pitch, _ = bench.attitude_deg()
    assert est_roll == pytest.approx(roll, abs=2.0)
    assert est_pitch == pytest.approx(pitch, abs=2.0)


def test_raw_imu_shows_gravity_in_the_chip_axes_at_a_tilt(bench):
    bench.tilt(pitch=8, roll=10)
    bench.steps(20)
    th, ph = math.radians(8), math.radians(10)
    # chip = (x, -y, -z) of the body's specific force (g sin th, -g sin ph cos th, -g cos ph cos th)
    want = ACC_1G * np.array([math.sin(th), math.sin(ph) * math.cos(th),
                              math.cos(ph) * math.cos(th)])
    assert np.abs(np.array(bench.ask("RAW_IMU")["acc"]) - want).max() <= 1.0


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_gyro_axes_drive_the_estimate_the_right_way(elf, axis):
    """A spin at 20 deg/s about one free body axis (no drag, no moment) for 0.5 s: the estimate
    moves with it (the accelerometer's pull is slow), so a wrong gyro sign or axis shows. x is
    left free so that the body turns about Bcm (with x, y and z all held the stand would pivot
    it about C, where gravity's moment would speed the spin up)."""
    b = Bench(elf, "onboard", free_dof="x" + "rpy"[axis],
              plant_params={"cx": 0, "cy": 0, "cz": 0})
    b.steps(round(0.5 / DT))
    rates = np.zeros(3)
    rates[axis] = math.radians(20.0)
    b.plant.plant.reset(rates=rates)
    b.steps(1)                                              # a 250 Hz sample of the spin
    raw = b.ask("RAW_IMU")
    b.steps(round(0.5 / DT))
    truth = np.degrees(b.plant.plant.state["ypr"][::-1])   # roll, pitch, yaw
    est = np.array(b.attitude_deg())
    assert truth[axis] == pytest.approx(20.0 * b.plant.plant.state["t"], abs=0.2)
    assert truth[axis] > 10
    assert est[axis] == pytest.approx(truth[axis], abs=2.0), est
    sign = [1, -1, -1][axis]                                # chip = (x, -y, -z) of the body
    assert raw["gyro"][axis] == pytest.approx(sign * 20.0 * GYRO_PER_DPS, abs=1)
    b.emu.close()


def test_the_flight_firmware_decodes_the_receiver(elf):
    """The PPM signal on ICP5 reaches MSP RC exactly; a signal loss falls back to the idle
    sticks once loss_ms has passed."""
    b = Bench(elf, "hil")
    live = 1 << P.enum("flags")["rc_live"]
    sticks = [1100, 1200, 1300, 1400, 1500, 1600, 1700, 1800]
    b.emu.set_rc(sticks)
    b.emu.rc_enable()
    b.steps(30)
    assert b.ask("RC")["channel"] == sticks
    assert b.ask("QH_TELEMETRY")["flags"] & live
    b.emu.set_rc(sticks[::-1])
    b.steps(10)
    assert b.ask("RC")["channel"] == sticks[::-1]
    b.emu.rc_enable(False)
    b.steps(round((P.raw["rc"]["loss_ms"] + 50) / 1000 / DT))
    assert b.ask("RC")["channel"] == [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]
    assert not b.ask("QH_TELEMETRY")["flags"] & live
    b.emu.close()


def test_lockstep_feeds_the_chip_and_the_receiver_every_step(elf, tmp_path):
    """The HIL-source hover of the acceptance tests, now with the MPU-6050 and a receiver whose
    signal is lost half-way: the loop is unchanged, the firmware sees both."""
    sc = scenario.hover(2.0)
    sticks = [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]
    imu = ImuModel(noise_gyro=0.01, noise_acc=0.05, seed=4)
    result = LockstepRun(elf, sc, tmp_path / "hover.csv", imu=imu,
                         rc_schedule=lambda t: sticks if t < 1.0 else None).run()
    assert result.telemetry["flags"] & 1 << P.enum("flags")["imu_present"]
    s = result.emulator
    assert s["mpu6050_reads"] >= 1
    pre_flight = s["emulated_s"] - sc.duration
    frame_s = P.raw["rc"]["frame_us"] * 1e-6
    assert s["ppm_frames"] == pytest.approx((pre_flight + 1.0) / frame_s, abs=2)
    assert np.max(np.abs(result.final_state[:3])) <= 0.05


def test_mocap_source_hovers_on_the_onboard_attitude(elf, tmp_path):
    """Roll, pitch and the body rates from the emulated MPU-6050 through the firmware's filter,
    position and yaw from the host: the vehicle still holds its hover."""
    imu = ImuModel(noise_gyro=0.005, noise_acc=0.05, seed=1)
    result = LockstepRun(elf, scenario.hover(5.0), tmp_path / "mocap.csv", source="mocap",
                         imu=imu).run()
    assert result.telemetry["source"] == SOURCES["mocap"]
    assert result.emulator["mpu6050_reads"] >= 250 * 5
    assert np.max(np.abs(result.final_state[:3])) <= 0.10


def test_onboard_sensing_runs_are_byte_identical(elf, tmp_path):
    logs = []
    for name in ("a", "b"):
        imu = ImuModel(noise_gyro=0.01, noise_acc=0.1, bias_gyro=(0.002, 0, 0), seed=9)
        LockstepRun(elf, scenario.step("pitch", window=1.0), tmp_path / f"{name}.csv",
                    source="mocap", imu=imu,
                    rc_schedule=lambda t: [1500 + round(100 * t)] * 8 if t < 1.5 else None).run()
        logs.append((tmp_path / f"{name}.csv").read_bytes())
    assert logs[0] == logs[1] and len(logs[0]) > 10_000
