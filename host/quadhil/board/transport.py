"""Byte transports to a board: a serial device or any pyserial URL (socket://, loop://), or the
firmware ELF under the in-process emulator with its EEPROM in a file."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Protocol as TypingProtocol

from quadhil import protocol
from quadhil.board.msp import LinkLost, NoSuchPort


class Transport(TypingProtocol):
    name: str

    def write(self, data: bytes) -> None: ...

    def read(self, timeout: float) -> bytes: ...

    def now(self) -> float: ...

    def close(self) -> None: ...


class SerialTransport:
    """A pyserial URL: /dev/ttyUSB0, socket://127.0.0.1:5760, loop://. Time is wall time."""

    def __init__(self, url: str, baud: int | None = None) -> None:
        import serial       # pyserial's import costs ~50 ms; emulated targets never need it

        self.name = url
        baud = baud or protocol.load().raw["link"]["baud"]
        try:
            self.port = serial.serial_for_url(url, baudrate=baud, timeout=0.01)
        except (serial.SerialException, ValueError, OSError) as e:
            raise NoSuchPort(f"cannot open {url}: {e}") from None
        self._errors = (serial.SerialException, OSError)
        # the emulator's bridge closes a second TCP client at once, and a silent one later
        self._why = (" (the emulator's TCP port serves one client at a time, and drops a "
                     "silent one)") if url.startswith("socket://") else ""

    def write(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except self._errors as e:
            raise LinkLost(f"{self.name}: link lost: {e}{self._why}") from None

    def read(self, timeout: float) -> bytes:
        try:
            self.port.timeout = timeout
            first = self.port.read(1)
            return first + self.port.read(self.port.in_waiting) if first else b""
        except self._errors as e:
            raise LinkLost(f"{self.name}: link lost: {e}{self._why}") from None

    def read_nowait(self) -> bytes:
        try:
            n = self.port.in_waiting
            return self.port.read(n) if n else b""
        except self._errors as e:
            raise LinkLost(f"{self.name}: link lost: {e}{self._why}") from None

    def now(self) -> float:
        return time.monotonic()

    def close(self) -> None:
        self.port.close()


class EmulatorTransport:
    """MSP over the emulated UART0. Reading advances emulated time in 1 ms slices, and now() is
    emulated time, so a request gets its reply within bounded emulated time."""

    SLICE_S = 0.001

    def __init__(self, elf: Path, eeprom: Path) -> None:
        from quadhil.emulator import Emulator   # loads libquademu: only for emulated targets

        if not elf.exists():
            raise NoSuchPort(f"emu: firmware ELF {elf} not found (run `quadhil build`)")
        eeprom.parent.mkdir(parents=True, exist_ok=True)
        self.name = f"emu:{elf.name}"
        self.emu = Emulator(str(elf), eeprom_path=str(eeprom))
        self.slice = round(self.SLICE_S * self.emu.frequency)
        self.emu.step(round(protocol.load().boot_s * self.emu.frequency))
        self.emu.uart_read(0)

    def write(self, data: bytes) -> None:
        self.emu.uart_write(0, data)

    def read(self, timeout: float) -> bytes:
        out = b""
        for _ in range(max(1, round(timeout / self.SLICE_S))):
            self.emu.step(self.slice)
            out += self.emu.uart_read(0)
            if out:
                return out
        return out

    def now(self) -> float:
        return self.emu.time_s

    def close(self) -> None:
        self.emu.close()
