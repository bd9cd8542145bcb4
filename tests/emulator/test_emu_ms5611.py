"""The emulated MS5611 barometer on TWI 0, command by command, through the I2C test firmware
(fw/mpu.c): PROM and its CRC-4, conversion timing on emulated cycles, the ADC's read-once and
read-during-conversion zeros, the inverse compensation checked against the datasheet's own
formulas, sharing the bus with the MPU-6050, and the API's argument checks."""

import struct

import pytest

from emu_helpers import MS, run_ms
from quadhil.emulator import Emulator, EmulatorError
from test_emu_mpu6050 import Bus

ADDR = 0x77
RESET, ADC_READ, PROM = 0x1E, 0x00, 0xA0
D1 = {256: 0x40, 512: 0x42, 1024: 0x44, 2048: 0x46, 4096: 0x48}
D2 = {osr: cmd + 0x10 for osr, cmd in D1.items()}
# the datasheet's maximum conversion times, ms
T_CONV = {256: 0.60, 512: 1.17, 1024: 2.28, 2048: 4.54, 4096: 9.04}


def crc4(words):
    """AN520's CRC-4 of the eight PROM words, written independently of the emulator's."""
    data = [w for w in words]
    data[7] &= 0xFF00
    rem = 0
    for byte in b"".join(struct.pack(">H", w) for w in data):
        rem ^= byte
        for _ in range(8):
            rem = ((rem << 1) ^ 0x3000) & 0xFFFF if rem & 0x8000 else (rem << 1) & 0xFFFF
    return rem >> 12 & 0xF


def compensate(c, d1, d2):
    """The datasheet's first- and second-order compensation: (TEMP [0.01 C], P [Pa])."""
    dt = d2 - c[5] * 256
    temp = 2000 + (dt * c[6] >> 23)
    off = c[2] * 65536 + (c[4] * dt >> 7)
    sens = c[1] * 32768 + (c[3] * dt >> 8)
    if temp < 2000:
        t2 = dt * dt >> 31
        off2, sens2 = 5 * (temp - 2000) ** 2 // 2, 5 * (temp - 2000) ** 2 // 4
        if temp < -1500:
            off2 += 7 * (temp + 1500) ** 2
            sens2 += 11 * (temp + 1500) ** 2 // 2
        temp, off, sens = temp - t2, off - off2, sens - sens2
    return temp, ((d1 * sens >> 21) - off) >> 15


class Baro:
    def __init__(self, bus):
        self.bus = bus

    def command(self, cmd):
        """One command byte after SLA+W (the test firmware's register write of no values)."""
        return self.bus.write(cmd, addr=ADDR)

    def answer(self, n):
        status, data = self.bus.read_here(n, addr=ADDR)
        assert status == 0
        return int.from_bytes(data, "big")

    def prom(self):
        words = []
        for i in range(8):
            assert self.command(PROM + 2 * i) == 0
            words.append(self.answer(2))
        return words

    def adc(self):
        assert self.command(ADC_READ) == 0
        return self.answer(3)

    def convert(self, cmd, wait_ms=10):
        assert self.command(cmd) == 0
        run_ms(self.bus.emu, wait_ms)
        return self.adc()


@pytest.fixture
def emu(fw):
    with Emulator(fw["mpu"], mpu6050=True, ms5611=True) as e:
        yield e


@pytest.fixture
def baro(emu):
    return Baro(Bus(emu))


def test_prom_holds_coefficients_and_a_valid_crc(baro):
    words = baro.prom()
    assert words[1:7] == [40127, 36924, 23317, 23282, 33464, 28312]   # datasheet example
    assert words[7] & 0xF == crc4(words)
    assert crc4(words) != crc4([words[0] ^ 1, *words[1:]])     # the CRC sees a flipped bit


def test_conversions_come_out_of_the_datasheet_compensation(emu, baro):
    c = baro.prom()
    for pressure, temp_c in [(101325.0, 25.0), (100009.0, 20.07), (95000.5, 5.0),
                             (80000.0, -20.0), (118000.0, 60.0)]:
        emu.ms5611_set(pressure, temp_c)
        d2 = baro.convert(D2[4096])
        d1 = baro.convert(D1[4096])
        temp, p = compensate(c, d1, d2)
        assert abs(temp - temp_c * 100) <= 1
        # the firmware's 1-Pa result truncates the host's value: P in [host - 1, host]
        assert pressure - 1 <= p <= pressure, (pressure, p)


def timed_command(emu, cmd, at_cycle=None, then=None):
    """The command byte at (about) at_cycle, its first three bytes sent ahead; returns the cycle
    the firmware answered it, which follows the bus transfer by the same delay for every
    command. then: the next command's first three bytes, queued at once."""
    if at_cycle is None:
        emu.uart_write(0, bytes([ord("W"), ADDR, cmd]))
        run_ms(emu, 0.5, step_ms=0.05)
    elif at_cycle > emu.cycle:
        emu.run_to(at_cycle)
    emu.uart_write(0, b"\0" + (bytes([ord("W"), ADDR, then]) if then is not None else b""))
    got = b""
    while len(got) < 2:
        emu.step(MS // 100)
        got += emu.uart_read(0)
    assert got == b"w\0", got
    return emu.cycle


def test_reading_before_the_conversion_time_gives_zero(emu, baro):
    baro.prom()
    for osr, t_ms in T_CONV.items():
        t_conv = t_ms * MS
        for fraction, ready in [(0.7, False), (1.1, True)]:
            start = timed_command(emu, D1[osr], then=ADC_READ)
            read = timed_command(emu, ADC_READ, start + round(fraction * t_conv) - MS // 10)
            assert (read - start < t_conv) == (not ready), (osr, fraction, read - start)
            value = baro.answer(3)
            assert (value > 0) == ready, (osr, fraction, value)
            if not ready:       # the read spoilt the conversion: it reads 0 when done too
                run_ms(emu, t_ms)
                assert baro.adc() == 0, osr
        assert baro.adc() == 0, osr              # a result is read once


def test_conversions_are_counted_and_reset_clears_a_result(emu, baro):
    before = emu.stats()["ms5611_conversions"]
    assert baro.convert(D2[256], wait_ms=1) > 0
    assert baro.command(D1[256]) == 0
    run_ms(emu, 1)
    assert baro.command(RESET) == 0
    assert baro.adc() == 0
    assert emu.stats()["ms5611_conversions"] == before + 2


def test_shares_the_bus_with_the_mpu6050(emu, baro):
    bus = baro.bus
    assert bus.reg(0x75) == 0x68                 # the MPU-6050 still answers at its address
    assert baro.prom()[1] == 40127
    assert bus.read(0x75, 1, addr=0x76)[0] != 0  # nobody at 0x76: NACK


def test_without_it_the_address_is_unanswered(fw):
    with Emulator(fw["mpu"], mpu6050=True) as e:
        bus = Bus(e)
        assert bus.write(PROM, addr=ADDR) != 0
        assert e.stats()["ms5611_conversions"] == 0


def test_another_parts_prom_reads_back_as_set_and_still_compensates(fw):
    words = [0x0042, 46372, 43981, 29059, 27842, 31553, 28165, 0x3a70]
    words[7] |= crc4(words)
    with Emulator(fw["mpu"], mpu6050=True, ms5611=True) as e:
        e.ms5611_prom_set(words)
        baro = Baro(Bus(e))
        assert baro.prom() == words
        e.ms5611_set(97000.4, 31.5)
        d2 = baro.convert(D2[4096])
        temp, p = compensate(words, baro.convert(D1[4096]), d2)
        assert abs(temp - 3150) <= 1 and 97000.4 - 1 <= p <= 97000.4


@pytest.mark.parametrize("args, message", [
    ((500.0, 25.0), "outside the chip's 1000..120000 Pa"),
    ((float("nan"), 25.0), "outside the chip's 1000..120000 Pa"),
    ((101325.0, 90.0), "outside the chip's -40..85 deg C"),
])
def test_set_refuses_values_beyond_the_chip(emu, args, message):
    with pytest.raises(EmulatorError, match=message):
        emu.ms5611_set(*args)


def test_attach_checks(fw):
    with Emulator(fw["mpu"]) as e:
        with pytest.raises(EmulatorError, match="no MS5611 attached"):
            e.ms5611_set(101325.0)
        with pytest.raises(EmulatorError, match="0x70 is not one the chip has"):
            e.ms5611_attach(0x70)
        e.ms5611_attach()
        with pytest.raises(EmulatorError, match="already attached at 0x77"):
            e.ms5611_attach(0x76)
        with pytest.raises(EmulatorError, match="the MS5611 already answers at 0x77"):
            e.mpu6050_attach(0x77)
        with pytest.raises(EmulatorError, match=r"PROM word 3 \(C3\) is 0"):
            e.ms5611_prom_set([0, 1, 2, 0, 4, 5, 6, 7])
        with pytest.raises(EmulatorError, match="eight 16-bit words"):
            e.ms5611_prom_set([1] * 7)
