"""The emulated RC receiver: a PPM sum signal on PL1 (ICP5) in protocol.toml's [rc] format,
decoded by a test firmware with Timer5 input capture at 0.5 us ticks (fw/ppm.c), which also
keeps PL1's pull-up on and writes PORTL every millisecond.

Edges land on their exact cycle or up to 4 cycles (one instruction or interrupt entry) late, so
a captured tick (8 cycles) can be one off: +-0.5 us is the accuracy, exact the common case."""

import struct

import numpy as np
import pytest

from emu_helpers import exchange, run_ms
from quadhil import protocol
from quadhil.emulator import Emulator, EmulatorError

RC = protocol.load().raw["rc"]
FRAME_US, MARK_US, SYNC_US = RC["frame_us"], RC["mark_us"], RC["sync_min_us"]
STICKS = [1000, 1234, 1501, 987, 2100, 900, 1999, 1750]
TICK_US = 0.5


def frames(data: bytes) -> list[tuple]:
    """Decoded frames in us: (channels[8], sync gap, shortest mark, longest mark)."""
    out, i = [], 0
    while i < len(data):
        if data[i] == ord("l"):                        # a PINL reply
            i += 2
            continue
        assert data[i] == 0xA7, data[i:].hex()
        if i + 23 > len(data):                         # the rest is still on the line
            break
        w = np.array(struct.unpack("<11H", data[i + 1:i + 23])) * TICK_US
        out.append((list(w[:8]), w[8], w[9], w[10]))
        i += 23
    return out


def pinl(emu) -> int:
    r = exchange(emu, 0, b"L", ms=5)
    return r[r.index(b"l") + 1]


@pytest.fixture
def emu(fw):
    with Emulator(fw["ppm"], mpu6050=True) as e:
        run_ms(e, 2)
        yield e


def test_every_channel_decodes_exactly(emu):
    emu.set_rc(STICKS)
    emu.rc_enable()
    run_ms(emu, 300, step_ms=8)
    got = frames(emu.uart_read(0))
    assert len(got) >= 12
    for ch, sync, mark_min, mark_max in got:
        assert np.abs(np.array(ch) - STICKS).max() <= TICK_US
        assert abs(sync - (FRAME_US - sum(STICKS))) <= TICK_US
        # PORTL writes never disturb the pin: its pull-up would cut the marks short
        assert MARK_US - TICK_US <= mark_min <= mark_max <= MARK_US + TICK_US
    s = emu.stats()
    assert s["ppm_late_max_cycles"] <= 4
    first_us = SYNC_US + MARK_US                        # the idle gap before the first frame
    assert s["ppm_frames"] == pytest.approx((300_000 - first_us) / FRAME_US, abs=1)


def test_within_half_a_microsecond_under_i2c_load(emu):
    """250 Hz 14-byte MPU-6050 reads busy the CPU and the bus: input capture still holds."""
    emu.mpu6050_set([0.0] * 3, [0.0, 0.0, 9.80665])
    emu.uart_write(0, b"I")
    emu.set_rc(STICKS)
    emu.rc_enable()
    run_ms(emu, 1000, step_ms=8)
    got = frames(emu.uart_read(0))
    assert len(got) >= 40
    err = np.array([np.array(ch) - STICKS for ch, *_ in got])
    assert np.abs(err).max() <= TICK_US
    s = emu.stats()
    assert s["mpu6050_reads"] >= 200                  # ticks lost while a frame is printed
    assert s["ppm_late_max_cycles"] <= 4


def test_new_values_take_effect_at_a_frame_boundary(emu):
    rng = np.random.default_rng(3)
    sets = [[int(v) for v in rng.integers(900, 2101, 8)] for _ in range(30)]
    emu.set_rc(sets[0])
    emu.rc_enable()
    for values in sets[1:]:
        run_ms(emu, int(rng.integers(5, 40)), step_ms=1)
        emu.set_rc(values)
    run_ms(emu, 100)
    got = [np.array(ch) for ch, *_ in frames(emu.uart_read(0))]
    order = []
    for ch in got:                                     # every frame is one whole set, never mixed
        match = [k for k, values in enumerate(sets) if np.abs(ch - values).max() <= TICK_US]
        assert len(match) == 1, ch
        order += match
    assert order == sorted(order) and order[-1] == len(sets) - 1


def test_channels_too_long_for_the_frame_stretch_it(emu):
    emu.set_rc([2600] * 8)
    emu.rc_enable()
    run_ms(emu, 200, step_ms=8)
    got = frames(emu.uart_read(0))
    assert got
    for ch, sync, *_ in got:
        assert np.abs(np.array(ch) - 2600).max() <= TICK_US
        assert abs(sync - (SYNC_US + MARK_US)) <= TICK_US


def test_signal_loss_idles_high_and_the_signal_resumes(emu):
    emu.set_rc(STICKS)
    emu.rc_enable()
    run_ms(emu, 100, step_ms=8)
    assert frames(emu.uart_read(0))
    emu.rc_enable(False)
    run_ms(emu, 30)
    emu.uart_read(0)
    n = emu.stats()["ppm_frames"]
    run_ms(emu, 200, step_ms=8)
    assert pinl(emu) & 0x02
    assert frames(emu.uart_read(0)) == [] and emu.stats()["ppm_frames"] == n
    emu.rc_enable(True)
    run_ms(emu, 100, step_ms=8)
    got = frames(emu.uart_read(0))
    assert got and all(np.abs(np.array(ch) - STICKS).max() <= TICK_US for ch, *_ in got)


def test_the_signal_survives_a_firmware_reset(emu):
    emu.set_rc(STICKS)
    emu.rc_enable()
    run_ms(emu, 50)
    emu.uart_write(0, b"X")                             # watchdog reset
    run_ms(emu, 150, step_ms=8)
    assert emu.resets == 1
    emu.uart_read(0)
    run_ms(emu, 200, step_ms=8)
    got = frames(emu.uart_read(0))
    assert len(got) >= 7
    assert all(np.abs(np.array(ch) - STICKS).max() <= TICK_US for ch, *_ in got)
    emu.rc_enable(False)
    emu.uart_write(0, b"X")                             # a reset while the line idles high
    run_ms(emu, 150, step_ms=8)
    assert pinl(emu) & 0x02


def test_bad_channel_values_are_refused(emu):
    with pytest.raises(EmulatorError, match="qe_ppm_set first"):
        emu.rc_enable()
    with pytest.raises(EmulatorError, match="8 channels"):
        emu.set_rc(STICKS[:7])
    with pytest.raises(EmulatorError, match="channel 3: 300 us is not longer than the 300 us"):
        emu.set_rc([1500, 1500, 300, 1500, 1500, 1500, 1500, 1500])
    with pytest.raises(EmulatorError, match="out of range"):
        emu.set_rc([70000] * 8)
