"""The register readout (motors_us) agrees with the pulse widths timed from the compare-output
pin edges within 1 us, over a sweep of commands."""

import random

import numpy as np

from emu_helpers import run_ms
from quadhil.emulator import Emulator


def test_register_readout_matches_pin_edges(fw):
    rng = random.Random(7)
    with Emulator(fw["echo"]) as emu:
        emu.enable_edge_capture()
        run_ms(emu, 5)
        worst = 0.0
        for _ in range(20):
            for motor in range(1, 5):
                us = rng.randrange(900, 2100)
                emu.uart_write(0, bytes([0xA5, motor, us & 0xFF, us >> 8]))
            # an OCR write that crosses TCNT can cut one pulse short (no double buffering in
            # simavr): let the change settle, then compare whole pulses only
            run_ms(emu, 10)
            emu.edge_pulses_us()
            run_ms(emu, 30)
            regs = emu.motors_us()
            for m, pulses in enumerate(emu.edge_pulses_us()):
                assert len(pulses) >= 11                # 400 Hz for 30 ms
                worst = max(worst, np.abs(pulses - regs[m]).max())
        assert worst <= 1.0
        print(f"worst register-vs-edge difference: {worst:.4f} us")


def test_edge_capture_off_records_nothing(fw):
    with Emulator(fw["echo"]) as emu:
        run_ms(emu, 20)
        assert all(len(p) == 0 for p in emu.edge_pulses_us())
        emu.enable_edge_capture()
        run_ms(emu, 20)
        emu.enable_edge_capture(False)
        emu.edge_pulses_us()
        run_ms(emu, 20)
        assert all(len(p) == 0 for p in emu.edge_pulses_us())
