"""Small helpers shared by the emulator tests."""

from quadhil.emulator import F_CPU

MS = F_CPU // 1000


def run_ms(emu, ms: float, step_ms: float = 1) -> None:
    for _ in range(int(ms / step_ms)):
        emu.step(int(step_ms * MS))


def exchange(emu, port: int, data: bytes, ms: float = 50) -> bytes:
    """Write, run ms of emulated time, return what the firmware sent back."""
    emu.uart_write(port, data)
    run_ms(emu, ms)
    return emu.uart_read(port)
