"""Two lockstep runs with the same inputs give identical UART bytes, motor traces, statistics
and VCD traces."""

import random

import numpy as np

from emu_helpers import MS
from quadhil.emulator import Emulator


def closed_loop_like_run(elf, vcd_path) -> tuple:
    rng = random.Random(1234)
    motors, uart0, uart1 = [], [], []
    with Emulator(elf, vcd_path=vcd_path) as emu:
        emu.uart_write(0, bytes([0xA6, 40]))            # 40 % CPU load per 1 ms tick
        for step in range(250):                         # 2 s of 8 ms steps
            data = bytes(rng.randrange(32, 127) for _ in range(rng.randrange(0, 40)))
            if step % 5 == 0:
                us = rng.randrange(1000, 2000)
                data += bytes([0xA5, rng.randrange(1, 5), us & 0xFF, us >> 8])
            motors.append(emu.step_with_input(8 * MS, 0, data))
            if step % 3 == 0:
                emu.uart_write(1, data[:10])
            uart0.append(emu.uart_read(0))
            uart1.append(emu.uart_read(1))
        stats = emu.stats()
    del stats["wall_s"], stats["realtime_factor"]
    return np.array(motors), uart0, uart1, stats


def test_same_inputs_same_outputs(fw, tmp_path):
    a = closed_loop_like_run(fw["echo"], tmp_path / "a.vcd")
    b = closed_loop_like_run(fw["echo"], tmp_path / "b.vcd")
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1] and a[2] == b[2]
    assert a[3] == b[3]
    assert (tmp_path / "a.vcd").read_bytes() == (tmp_path / "b.vcd").read_bytes()
    # and the run did something: motors moved, bytes flowed, nothing was lost
    assert len(np.unique(a[0])) > 10
    assert sum(map(len, a[1])) > 2000 and a[3]["uart"][0]["dropped"] == 0
