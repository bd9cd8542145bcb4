"""Byte transports to a board: a serial device or a pyserial URL (loop://, rfc2217://...), a
TCP port (socket://HOST:PORT, as `quadhil emu --tcp` serves), or the firmware ELF under the
in-process emulator with its EEPROM in a file."""

from __future__ import annotations

import select
import socket
import time
from urllib.parse import urlsplit
from pathlib import Path
from typing import Protocol as TypingProtocol

from quadhil import protocol
from quadhil.board.msp import LinkLost, NoSuchPort
from quadhil.pio import firmware_elf
from quadhil.errors import InputError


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

    def write(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except self._errors as e:
            raise LinkLost(f"{self.name}: link lost: {e}") from None

    def read(self, timeout: float) -> bytes:
        try:
            self.port.timeout = timeout
            first = self.port.read(1)
            return first + self.port.read(self.port.in_waiting) if first else b""
        except self._errors as e:
            raise LinkLost(f"{self.name}: link lost: {e}") from None

    def read_nowait(self) -> bytes:
        try:
            n = self.port.in_waiting
            return self.port.read(n) if n else b""
        except self._errors as e:
            raise LinkLost(f"{self.name}: link lost: {e}") from None

    def now(self) -> float:
        return time.monotonic()

    def close(self) -> None:
        self.port.close()


class SocketTransport:
    """socket://HOST:PORT on a plain TCP socket (pyserial's socket handler sleeps 0.3 s in every
    close, which a one-request command such as `pid get` would spend waiting). Wall time."""

    CONNECT_S = 5.0
    # the emulator's bridge closes a second TCP client at once, and a silent one later
    WHY = " (the emulator's TCP port serves one client at a time, and drops a silent one)"

    def __init__(self, url: str) -> None:
        self.name = url
        try:
            parts = urlsplit(url)
            address = (parts.hostname or "127.0.0.1", parts.port)
            if parts.port is None:
                raise InputError("no port")
            self.sock = socket.create_connection(address, timeout=self.CONNECT_S)
        except (ValueError, OSError) as e:
            raise NoSuchPort(f"cannot open {url}: {e}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def write(self, data: bytes) -> None:
        try:
            self.sock.sendall(data)
        except OSError as e:
            raise LinkLost(f"{self.name}: link lost: {e}{self.WHY}") from None

    def read(self, timeout: float) -> bytes:
        try:
            if not select.select([self.sock], [], [], timeout)[0]:
                return b""
            data = self.sock.recv(65536)
        except OSError as e:
            raise LinkLost(f"{self.name}: link lost: {e}{self.WHY}") from None
        if not data:
            raise LinkLost(f"{self.name}: link lost: the other end closed the connection{self.WHY}")
        return data

    def read_nowait(self) -> bytes:
        return self.read(0.0)

    def now(self) -> float:
        return time.monotonic()

    def close(self) -> None:
        self.sock.close()


def open_transport(url: str) -> SerialTransport | SocketTransport:
    """The transport for a device path or URL: socket:// on a plain socket, the rest pyserial."""
    return SocketTransport(url) if url.startswith("socket://") else SerialTransport(url)


class EmulatorTransport:
    """MSP over the emulated UART0. Reading advances emulated time in 1 ms slices, and now() is
    emulated time, so a request gets its reply within bounded emulated time."""

    SLICE_S = 0.001

    def __init__(self, elf: Path, eeprom: Path) -> None:
        from quadhil.emulator import Emulator   # loads libquademu: only for emulated targets

        elf = firmware_elf(elf)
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
