"""The emulated MPU-6050 on TWI 0, register by register, through a test firmware that performs
I2C transfers on command (fw/mpu.c): identity, sleep, range scaling and saturation, axis order,
auto-increment, burst consistency, a missing device, and the API's argument checks."""

import math
import struct

import numpy as np
import pytest

from emu_helpers import exchange, run_ms
from quadhil.emulator import Emulator, EmulatorError

ADDR = 0x68
WHO_AM_I, PWR_MGMT_1, SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG = \
    0x75, 0x6B, 0x19, 0x1A, 0x1B, 0x1C
DATA = 0x3B
G = 9.80665
NACK = 0x30     # simavr 1.6 reports an unanswered SLA+W as a NACKed data byte


class Bus:
    """The test firmware's I2C commands, one exchange each."""

    def __init__(self, emu):
        self.emu = emu
        run_ms(emu, 2)

    def read(self, reg, n, addr=ADDR):
        r = exchange(self.emu, 0, bytes([ord("R"), addr, reg, n]), ms=5)
        assert r[:1] == b"r" and r[2] == n and len(r) == 3 + n, r
        return r[1], r[3:]

    def read_here(self, n, addr=ADDR):
        r = exchange(self.emu, 0, bytes([ord("Q"), addr, n]), ms=5)
        assert r[:1] == b"q" and len(r) == 3 + n, r
        return r[1], r[3:]

    def write(self, reg, *values, addr=ADDR):
        r = exchange(self.emu, 0, bytes([ord("W"), addr, reg, len(values), *values]), ms=5)
        assert r[:1] == b"w" and len(r) == 2, r
        return r[1]

    def reg(self, reg):
        status, data = self.read(reg, 1)
        assert status == 0
        return data[0]

    def sample(self):
        """accel xyz, temperature, gyro xyz as int16."""
        status, data = self.read(DATA, 14)
        assert status == 0
        return struct.unpack(">7h", data)


@pytest.fixture
def emu(fw):
    with Emulator(fw["mpu"], mpu6050=True) as e:
        yield e


@pytest.fixture
def bus(emu):
    return Bus(emu)


@pytest.fixture
def awake(bus):
    assert bus.write(PWR_MGMT_1, 0x01) == 0     # wake, clock from the X gyro
    return bus


def test_identity_and_reset_state(bus):
    assert bus.reg(WHO_AM_I) == 0x68
    assert bus.reg(PWR_MGMT_1) == 0x40          # asleep after power-on
    for reg in (SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG):
        assert bus.reg(reg) == 0


def test_asleep_the_data_registers_read_zero_until_woken(emu, bus):
    emu.mpu6050_set([0.1, 0.2, 0.3], [1.0, 2.0, G], 30.0)
    assert bus.sample() == (0,) * 7
    assert bus.write(PWR_MGMT_1, 0x00) == 0
    assert bus.sample() != (0,) * 7


def test_until_set_the_chip_lies_flat_and_still(awake):
    assert awake.sample() == (0, 0, 16384, round((25.0 - 36.53) * 340), 0, 0, 0)


def test_an_asleep_chip_keeps_its_last_sample(emu, awake):
    emu.mpu6050_set([0.0] * 3, [0.0, 0.0, G])
    before = awake.sample()
    assert awake.write(PWR_MGMT_1, 0x41) == 0
    emu.mpu6050_set([1.0] * 3, [5.0, 5.0, 5.0])
    assert awake.sample() == before


@pytest.mark.parametrize("fs_sel, lsb_per_dps", [(0, 131.0), (1, 65.5), (2, 32.8), (3, 16.4)])
def test_gyro_full_scale_ranges(emu, awake, fs_sel, lsb_per_dps):
    assert awake.write(GYRO_CONFIG, fs_sel << 3) == 0
    dps = np.array([100.0, -37.5, 211.0]) * (fs_sel + 1) / 4
    emu.mpu6050_set(np.radians(dps), [0.0, 0.0, 0.0])
    assert awake.sample()[4:] == tuple(int(round(v * lsb_per_dps)) for v in dps)


@pytest.mark.parametrize("afs_sel, lsb_per_g", [(0, 16384), (1, 8192), (2, 4096), (3, 2048)])
def test_accel_full_scale_ranges(emu, awake, afs_sel, lsb_per_g):
    assert awake.write(ACCEL_CONFIG, afs_sel << 3) == 0
    g = np.array([0.5, -1.25, 1.0]) * (afs_sel + 1) / 2
    emu.mpu6050_set([0.0] * 3, g * G)
    assert awake.sample()[:3] == tuple(int(round(v * lsb_per_g)) for v in g)


def test_out_of_range_values_saturate(emu, awake):
    emu.mpu6050_set(np.radians([300.0, -300.0, 249.0]), np.array([3.0, -3.0, 1.0]) * G)
    acc, gyro = awake.sample()[:3], awake.sample()[4:]
    assert acc == (32767, -32768, 16384)
    assert gyro == (32767, -32768, round(249 * 131))


def test_axis_order_and_temperature(emu, awake):
    assert awake.write(GYRO_CONFIG, 0x18, 0x10) == 0     # one write, auto-increment
    assert (awake.reg(GYRO_CONFIG), awake.reg(ACCEL_CONFIG)) == (0x18, 0x10)
    emu.mpu6050_set(np.radians([10.0, 20.0, 30.0]), np.array([0.1, 0.2, 0.3]) * G, 25.0)
    ax, ay, az, temp, gx, gy, gz = awake.sample()
    assert (ax, ay, az) == (410, 819, 1229)          # 4096 LSB/g
    assert (gx, gy, gz) == (164, 328, 492)           # 16.4 LSB/(deg/s)
    assert temp == round((25.0 - 36.53) * 340)       # datasheet: T = raw / 340 + 36.53
    assert temp / 340 + 36.53 == pytest.approx(25.0, abs=0.003)


def test_pointer_auto_increments_and_survives_the_transfer(emu, awake):
    emu.mpu6050_set([0.0] * 3, [0.0, 0.0, G])
    status, head = awake.read(DATA, 4)               # accel x, y
    assert status == 0
    status, rest = awake.read_here(10)               # SLA+R only: carries on at accel z
    assert status == 0
    assert struct.unpack(">h", rest[:2])[0] == 16384
    status, wrapped = awake.read(0x7F, 2)            # the pointer wraps at the end of the map
    assert status == 0 and wrapped == bytes([0, 0])


def test_read_only_registers_ignore_writes(emu, awake):
    assert awake.write(WHO_AM_I, 0x12) == 0
    assert awake.reg(WHO_AM_I) == 0x68
    emu.mpu6050_set([0.0] * 3, [0.0, 0.0, G])
    assert awake.write(DATA, 0x7F, 0x7F) == 0
    assert awake.sample()[0] == 0


def test_device_reset_restores_the_power_on_state(emu, awake):
    assert awake.write(GYRO_CONFIG, 0x18) == 0
    assert awake.write(PWR_MGMT_1, 0x80) == 0
    assert (awake.reg(PWR_MGMT_1), awake.reg(GYRO_CONFIG), awake.reg(WHO_AM_I)) == (0x40, 0, 0x68)


def test_each_burst_is_one_sample_while_the_values_change_every_microsecond(emu, awake):
    """The values change 16 cycles apart, ~150 times during one 14-byte burst; a burst must
    still hold one sample: every axis carries the same counter."""
    emu.uart_write(0, b"B\x08")
    for k in range(6000):                            # 6 ms, a microsecond at a time
        emu.mpu6050_set([math.radians(k / 131.0)] * 3, [k * G / 16384] * 3)
        emu.step(16)
    run_ms(emu, 20)                                  # the 122-byte reply takes 12 ms
    r = emu.uart_read(0)
    assert r[:2] == b"b\x08" and len(r) == 2 + 8 * 15
    counters = []
    for i in range(8):
        chunk = r[2 + 15 * i: 17 + 15 * i]
        assert chunk[0] == 0
        ax, ay, az, _, gx, gy, gz = struct.unpack(">7h", chunk[1:])
        assert ax == ay == az == gx == gy == gz, (i, chunk.hex())
        counters.append(ax)
    assert len(set(counters)) == 8                   # and the samples did move between bursts
    assert emu.stats()["mpu6050_reads"] >= 8


def test_a_missing_device_is_nacked_and_nothing_hangs(fw):
    with Emulator(fw["mpu"]) as emu:                 # no MPU-6050 on the bus
        bus = Bus(emu)
        assert bus.read(WHO_AM_I, 1) == (NACK, b"\x00")
        assert bus.write(PWR_MGMT_1, 0x01) == NACK
        assert bus.read_here(3)[0] == 0x48           # SLA+R not acknowledged
        assert emu.stats()["mpu6050_reads"] == 0


def test_only_the_chip_s_address_answers(fw):
    with Emulator(fw["mpu"]) as emu:
        emu.mpu6050_attach(0x69)                     # AD0 high
        bus = Bus(emu)
        assert bus.read(WHO_AM_I, 1, addr=0x68)[0] == NACK
        assert bus.read(WHO_AM_I, 1, addr=0x69) == (0, b"\x68")   # WHO_AM_I ignores AD0


def test_api_errors(fw):
    with Emulator(fw["mpu"]) as emu:
        with pytest.raises(EmulatorError, match="no MPU-6050 attached"):
            emu.mpu6050_set([0.0] * 3, [0.0] * 3)
        with pytest.raises(EmulatorError, match="7-bit"):
            emu.mpu6050_attach(0x80)
        emu.mpu6050_attach()
        with pytest.raises(EmulatorError, match="already attached at 0x68"):
            emu.mpu6050_attach(0x69)
        with pytest.raises(EmulatorError, match="finite"):
            emu.mpu6050_set([math.nan, 0.0, 0.0], [0.0] * 3)
        with pytest.raises(ValueError):
            emu.mpu6050_set([0.0] * 2, [0.0] * 3)
