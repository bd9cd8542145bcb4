"""The board side of a closed loop. One exchange per step: the step's MSP bytes go to the board,
its replies are fed to the link's ReplyMatcher, and the motor pulses come back when they can be
known (from the emulator's timer registers; a real board's reach the load cell instead)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from quadhil.board.client import MspClient
from quadhil.board.replies import ReplyMatcher
from quadhil.emulator import Emulator


class EmulatorLink:
    """The firmware under the emulator, in lockstep: the bytes are queued on UART0 and the
    emulator advances exactly `cycles`. `onboard(t)` sets the board's own sensor inputs (IMU,
    RC receiver) for the coming step. With jitter the bytes arrive a seeded random number of
    cycles (up to jitter_cycles) into the step."""

    def __init__(self, emu: Emulator, cycles: int, onboard: Callable[[float], None],
                 rng: np.random.Generator, jitter_cycles: int = 0) -> None:
        self.emu = emu
        self.name = f"emu:{emu.elf_path.name}"
        self.cycles = cycles
        self.onboard = onboard
        self.rng = rng
        self.jitter_cycles = jitter_cycles
        self.matcher = ReplyMatcher()

    def exchange(self, data: bytes, t: float = 0.0) -> np.ndarray:
        self.onboard(t)
        if self.jitter_cycles:
            j = int(self.rng.integers(0, 2 * self.jitter_cycles + 1))
            self.emu.step(j)
            motors = self.emu.step_with_input(self.cycles - j, 0, data)
        else:
            motors = self.emu.step_with_input(self.cycles, 0, data)
        self.matcher.feed(self.emu.uart_read(0))
        return motors


class SerialLink:
    """A board on a serial port (or the free-running emulator behind a pty / TCP): the bytes
    are written, whatever the board has sent meanwhile is read without waiting."""

    def __init__(self, client: MspClient) -> None:
        self.client = client
        self.name = client.t.name
        self.matcher = client.matcher

    def exchange(self, data: bytes, t: float = 0.0) -> None:
        self.client.t.write(data)
        self.matcher.feed(self.client.t.read_nowait())
